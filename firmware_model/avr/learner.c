/* The DJSM runtime, statement for statement the model's Learner: the same
 * xorshift32 draws in the same places, the same tables in the same order, so the
 * same frames give the same DRIVE, EVENT and HOME frames. */
#include "avr_config.h"
#include "kb.h"
#include "learner.h"

learner_public_t learner;

/* Everything else of the learner: 16 bytes in the model's memory map, a little more
 * here since a "no value" is a flag beside the value rather than -1. */
static struct {
    const config_t *cfg;
    uint64_t features;
    uint32_t rng;
    uint8_t seen;              /* sensor k sees the line: bit k-1 (hysteresis state) */
    bool approaching;
    bool waiting_home;
    bool lost_valid;           /* lost_t0 holds a time (the model's NONE otherwise) */
    uint32_t lost_t0;
    uint8_t line_side;
    uint8_t last_seen;
    uint8_t side_pair;         /* memory pair "side" (1 or 2), 0: none */
    uint8_t sighted_pair;      /* memory pair "sighted" (1 or 2), 0: none */
    bool sighted;              /* the line was in sight since home or the start of the mode */
    int16_t hold_s;            /* -1: no pending example */
    uint8_t hold_action;
    uint8_t hold_source;
    uint32_t hold_t0;
    int16_t passing_s;         /* variant settle: the state whose move waits a tick to be judged; -1: none */
    uint8_t passing_action;
    uint16_t passing_to;       /* the state it changed to */
    uint8_t way_n;             /* variant passed: the states the hold passed on its way, */
    uint16_t way[MM_PASSED_STATES];  /* with the line on the half its pivot turns to only */
    uint8_t passing_way_n;     /* ... and those of the move whose verdict waits (settle) */
    uint16_t passing_way[MM_PASSED_STATES];
    uint8_t last_action;       /* variant carry: the move driven at the last tick; 0: none since the mode began */
    bool last_by_rule;         /* variant onward: the knowledge base chose it */
} st;

#define LINE_LOST   0xAA       /* every sensor "does not see": 10 10 10 10 */
#define INNER_SENSORS 0x06     /* seen-mask bits of sensors 2 and 3 (bit k-1: sensor k) */
#define LEFT_HALF   0x03       /* away, inward, chase, vertex, seek: seen-mask bits of sensors 1, 2 */
#define RIGHT_HALF  0x0C       /* ... of sensors 3 and 4 */
#define STATE_MASK  0x0FFF     /* a word's state: 8 sensor bits, then 2 memory pairs */
#define S_MASK      0x00FF     /* ... of which the sensor bits */
#define SEEN_BITS   0x0F
#define SIDE_HELD   0x10
#define GREW_L      0x20
#define GREW_R      0x40

/* A switch is one bit of the 64-bit field (every caller names one FEAT_ constant):
 * test the one byte it is in, a byte load and AND on the AVR, not an AND of eight
 * bytes; the bit's place folds at compile time.  Byte i holds bits 8i..8i+7 on a
 * little-endian CPU, as the AVR and the machines the native build runs on are. */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "on() reads the feature field byte by byte, little-endian"
#endif
static inline __attribute__((always_inline)) bool on(uint64_t feature)
{
    uint8_t bit = (uint8_t)__builtin_ctzll(feature);
    return (((const uint8_t *)&st.features)[bit >> 3] >> (bit & 7)) & 1;
}

/* Time comparisons as the model's unbounded integers: a clock that went back
 * counts as a negative age. */
static bool age_below(uint32_t t, uint32_t t0, uint16_t limit)
{
    return t < t0 || t - t0 < limit;
}

static uint32_t rng_next(void)
{
    uint32_t x = st.rng;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    st.rng = x;
    return x;
}

static uint8_t rng_below(uint8_t n)
{
    return (uint8_t)(rng_next() % n);
}

static uint8_t popcount8(uint8_t x)
{
    uint8_t n = 0;
    for (; x; x &= (uint8_t)(x - 1))
        n++;
    return n;
}

static uint8_t popcount16(uint16_t x)
{
    return popcount8((uint8_t)x) + popcount8((uint8_t)(x >> 8));
}

/* One-hot C bit of action 1..4 (F B L R = 8 4 2 1) and back. */
static inline uint8_t action_bit(uint8_t a) { return (uint8_t)(1u << (4 - a)); }

static uint8_t word_action(uint16_t w)
{
    switch (w & WORD_C_MASK) {
    case 8: return ACT_F;
    case 4: return ACT_B;
    case 2: return ACT_L;
    case 1: return ACT_R;
    default: return 0;
    }
}

static inline uint16_t make_word(uint16_t s, uint8_t action)
{
    return (uint16_t)((s & STATE_MASK) << 4) | action_bit(action);
}

/* Memory pair j (1, 2) sits above the sensors: 01 when its fact holds, 10 when not. */
static uint16_t memory_pair(uint8_t j, bool holds)
{
    uint16_t bit = (uint16_t)(1u << (8 + 2 * (j - 1)));
    return holds ? bit : (uint16_t)(bit << 1);
}

static uint16_t memory(void)
{
    uint16_t bits = 0;
    if (st.side_pair)
        bits |= memory_pair(st.side_pair, st.line_side == ACT_L);
    if (st.sighted_pair)
        bits |= memory_pair(st.sighted_pair, st.sighted);
    return bits;
}

/* Bit k-1 set when sensor k sees: S has sensor k's "sees" bit at 1 << (8 - 2k). */
static uint8_t seen_mask(uint8_t s)
{
    return (uint8_t)(((s >> 6) & 1) | ((s >> 3) & 2) | (s & 4) | ((s << 3) & 8));
}

static bool target(uint16_t s)
{
    return (st.cfg->target_table >> seen_mask((uint8_t)s)) & 1;
}

static uint8_t other(uint8_t side)
{
    return side == ACT_R ? ACT_L : ACT_R;
}

static uint8_t bit_length(uint8_t x)
{
    uint8_t n = 0;
    for (; x; x >>= 1)
        n++;
    return n;
}

static uint8_t grown_side(uint8_t before, uint8_t seen)
{
    uint8_t fresh = seen & (uint8_t)~before;
    if (fresh < (uint8_t)(before & (uint8_t)-before))
        return ACT_L;  /* bit k-1 is sensor k, and sensor 1 is leftmost */
    if ((fresh & (uint8_t)((1u << bit_length(before)) - 1)) == 0)
        return ACT_R;
    return 0;
}

static uint8_t side_of(uint8_t seen)
{
    uint8_t outer = seen & 0x9, inner = seen & 0x6;
    if (outer == 0x1 || outer == 0x8)
        return outer == 0x1 ? ACT_L : ACT_R;
    if (inner == 0x2 || inner == 0x4)
        return inner == 0x2 ? ACT_L : ACT_R;
    return 0;
}

static uint8_t sensors_update(const uint16_t adc[4])
{
    uint8_t s = 0;
    for (uint8_t k = 0; k < 4; k++) {
        uint8_t bit = (uint8_t)(1u << k);
        if (adc[k] > st.cfg->threshold_on[k])
            st.seen |= bit;
        else if (adc[k] < st.cfg->threshold_off[k])
            st.seen &= (uint8_t)~bit;
        /* sensor k+1 owns bits 7-2k (does not see) and 6-2k (sees) */
        s |= (uint8_t)(((st.seen & bit) ? 1u : 2u) << (6 - 2 * k));
    }
    return s;
}

static void clear_hold(void)
{
    st.hold_s = -1;
    st.hold_action = 0;
    st.hold_t0 = 0;
    st.hold_source = SRC_RANDOM;
}

static inline void clear_passing(void) { st.passing_s = -1; }

void learner_init(const config_t *cfg)
{
    st.cfg = cfg;
    st.features = cfg->features;
    st.rng = cfg->seed ? cfg->seed : ZERO_SEED_REPLACEMENT;
    st.seen = 0;
    st.last_seen = 0;
    st.line_side = ACT_R;
    st.side_pair = on(FEAT_SIDE) ? 1 : 0;
    st.sighted_pair = on(FEAT_SIGHTED) ? (uint8_t)(st.side_pair + 1) : 0;
    st.sighted = false;
    learner.mode = cfg->boot_mode;
    st.approaching = on(FEAT_APPROACH) && learner.mode == MODE_LEARN_RL;
    st.lost_valid = false;
    st.lost_t0 = 0;
    learner.unknown_states = 0;
    learner.homes = 0;
    learner.t_ms = 0;
    clear_hold();
    clear_passing();
    st.waiting_home = false;
    st.last_action = 0;
    st.last_by_rule = false;
}

void learner_set_mode(uint8_t mode, uint32_t t_ms)
{
    learner.mode = mode;
    clear_hold();
    clear_passing();
    st.approaching = on(FEAT_APPROACH) && mode == MODE_LEARN_RL;
    st.lost_valid = false;
    st.line_side = ACT_R;  /* each start of work mode knows only what it sees */
    st.last_seen = 0;
    st.sighted = false;
    st.waiting_home = false;
    st.last_action = 0;
    st.last_by_rule = false;
    emit_event(t_ms, EV_MODE, 0, mode, 0);
}

void learner_homed(void)
{
    st.waiting_home = false;
    clear_hold();
    clear_passing();
    st.approaching = on(FEAT_APPROACH);
    st.lost_valid = false;
    st.last_seen = 0;
    st.sighted = false;
}

static decision_t drive(uint8_t action, uint8_t source)
{
    st.last_action = action;
    st.last_by_rule = source == SRC_HYPOTHESIS;
    decision_t d = {action, source};
    return d;
}

/* --- DJSM ------------------------------------------------------------------------ */

static uint8_t exact_bits(uint8_t sign, uint16_t s);

/* Whether (+)hypothesis state `hs` decides in S: embedded there, and with variant
 * blind, in the lost state, a hypothesis of the lost state (a rule of states with the
 * line in sight says nothing of where it went). */
static inline bool decides(uint16_t hs, uint16_t s)
{
    if ((hs & s) != hs)
        return false;
    return !on(FEAT_BLIND) || (uint8_t)s != LINE_LOST || (uint8_t)hs == LINE_LOST;
}

static uint8_t decide(uint16_t s)
{
    if (on(FEAT_EXACT)) {
        /* The one action of the (+)examples of exactly S that no (-)example of S contradicts. */
        uint8_t bits = exact_bits(SIGN_POS, s) & (uint8_t)~exact_bits(SIGN_NEG, s);
        if (bits && (bits & (bits - 1)) == 0)
            return word_action(bits);
    }
    const table_t *hyps = kb_hypotheses(SIGN_POS);
    uint8_t policy = st.cfg->conflict;
    uint16_t best_word = 0;
    uint8_t best_rank = 0;
    uint8_t votes[5] = {0, 0, 0, 0, 0};
    uint8_t embedded_n = 0;
    for (uint16_t i = 0; i < hyps->count; i++) {
        uint16_t h = hyps->w[i];
        if (!decides(WORD_STATE(h), s))
            continue;
        if (policy == CONFLICT_FIRST)
            return word_action(h);
        if (policy == CONFLICT_SPECIFIC) {
            uint8_t rank = popcount16(WORD_STATE(h));
            if (rank > best_rank) {
                best_rank = rank;
                best_word = h;
            }
        } else if (policy == CONFLICT_VOTE) {
            votes[word_action(h)]++;  /* at most 182 hypotheses: a byte holds the count */
            if (!best_word)
                best_word = h;
            embedded_n++;
        } else {
            embedded_n++;
        }
    }
    if (policy == CONFLICT_VOTE && embedded_n) {
        /* The action with most votes; ties to the oldest hypothesis that has it. */
        uint8_t top = 0;
        for (uint8_t a = 0; a < 5; a++)
            if (votes[a] > top)
                top = votes[a];
        for (uint16_t i = 0; i < hyps->count; i++) {
            uint16_t h = hyps->w[i];
            if (decides(WORD_STATE(h), s) && votes[word_action(h)] == top)
                return word_action(h);
        }
    }
    if (policy == CONFLICT_RANDOM && embedded_n) {
        uint8_t pick = rng_below(embedded_n);
        for (uint16_t i = 0; i < hyps->count; i++) {
            uint16_t h = hyps->w[i];
            if (decides(WORD_STATE(h), s) && pick-- == 0)
                return word_action(h);
        }
    }
    return best_word ? word_action(best_word) : 0;
}

/* C bits of the examples of `sign` stored for exactly S. */
static uint8_t exact_bits(uint8_t sign, uint16_t s)
{
    const table_t *ex = kb_examples(sign);
    uint8_t bits = 0;
    for (uint16_t i = 0; i < ex->count; i++)
        if (WORD_STATE(ex->w[i]) == s)
            bits |= (uint8_t)(ex->w[i] & WORD_C_MASK);
    return bits;
}

/* C bits of the embedded (-)hypotheses: actions that led nowhere before. */
static uint8_t invalid_bits(uint16_t s)
{
    const table_t *neg = kb_hypotheses(SIGN_NEG);
    uint8_t bits = 0;
    for (uint16_t i = 0; i < neg->count; i++) {
        uint16_t h = neg->w[i];
        uint16_t hs = WORD_STATE(h);
        if ((hs & s) == hs)
            bits |= (uint8_t)(h & WORD_C_MASK);
    }
    if (on(FEAT_NEGCASES))
        bits |= exact_bits(SIGN_NEG, s);
    return bits;
}

static const uint8_t ALL_MOVES[4] = {ACT_F, ACT_B, ACT_L, ACT_R};
static const uint8_t FORWARD_MOVES[3] = {ACT_F, ACT_L, ACT_R};

static const uint8_t *moves(uint8_t *n)
{
    if (on(FEAT_FORWARD)) {
        *n = 3;
        return FORWARD_MOVES;
    }
    *n = 4;
    return ALL_MOVES;
}

/* The moves S may draw: all four when no sensor sees the line under retreat. */
static const uint8_t *moves_of(uint16_t s, uint8_t *n)
{
    if ((uint8_t)s == LINE_LOST && on(FEAT_RETREAT)) {
        *n = 4;
        return ALL_MOVES;
    }
    return moves(n);
}

static uint8_t nearest_in(const table_t *words, uint16_t s, uint8_t invalid)
{
    uint8_t best_action = 0, best_distance = 99;
    for (uint16_t i = 0; i < words->count; i++) {
        uint16_t h = words->w[i];
        uint8_t action = word_action(h);
        /* action_bit(0) is undefined in the model (it raises); a stored word always has one. */
        if (invalid & action_bit(action))
            continue;
        uint8_t distance = popcount16(WORD_STATE(h) & (uint16_t)~s & STATE_MASK);
        if (distance < best_distance) {
            best_distance = distance;
            best_action = action;
        }
    }
    return best_action;
}

static uint8_t nearest(uint16_t s)
{
    uint8_t invalid = invalid_bits(s), n;
    const uint8_t *mv = moves(&n);
    bool all = true;
    for (uint8_t i = 0; i < n; i++)
        if (!(invalid & action_bit(mv[i])))
            all = false;
    if (all)
        invalid = 0;  /* (-)knowledge that rules out everything says nothing here */
    uint8_t action = nearest_in(kb_hypotheses(SIGN_POS), s, invalid);
    if (!action && on(FEAT_CASES))
        action = nearest_in(kb_examples(SIGN_POS), s, invalid);
    return action;
}

/* The half of the row a pivot turns to (inward, chase; 0 for F and B); the one it
 * turns away from (away) is the other half. */
static uint8_t turned_to(uint8_t action)
{
    return action == ACT_L ? LEFT_HALF : action == ACT_R ? RIGHT_HALF : 0;
}

static uint8_t turned_from(uint8_t action)
{
    return action == ACT_L ? RIGHT_HALF : action == ACT_R ? LEFT_HALF : 0;
}

/* Whether the seen mask has the line in that half of the row only; false for no half
 * and for a line out of sight. */
static bool within_half(uint8_t seen, uint8_t half)
{
    return half && seen && !(seen & (uint8_t)~half);
}

/* Variant ahead: F is drawn first among the untried moves of a state on the target
 * (eager does so only once every move has been tried there). */
static bool ahead(uint16_t s, const uint8_t *fresh, uint8_t k)
{
    if (!on(FEAT_AHEAD) || !target(s))
        return false;
    if (on(FEAT_CENTRAL) && !(seen_mask((uint8_t)s) & INNER_SENSORS))
        return false;
    for (uint8_t i = 0; i < k; i++)
        if (fresh[i] == ACT_F)
            return true;
    return false;
}

/* `turn` when it is among the k untried moves, else 0. */
static uint8_t if_untried(uint8_t turn, const uint8_t *fresh, uint8_t k)
{
    for (uint8_t i = 0; turn && i < k; i++)
        if (fresh[i] == turn)
            return turn;
    return 0;
}

/* Variant toward: the turn toward a lone outer sensor is drawn first among the
 * untried moves of a state on the target (0: none). */
static uint8_t toward(uint16_t s, const uint8_t *fresh, uint8_t k)
{
    if (!on(FEAT_TOWARD) || !target(s))
        return 0;
    uint8_t seen = seen_mask((uint8_t)s);
    return if_untried(seen == 0x1 ? ACT_L : seen == 0x8 ? ACT_R : 0, fresh, k);
}

/* Variant spent: whether every move of S has a (-)example there or is ruled out by a
 * (-)hypothesis (``invalid``); then all are drawn. */
static bool spent(uint16_t s, const uint8_t *mv, uint8_t n, uint8_t invalid)
{
    uint8_t bad = invalid | exact_bits(SIGN_NEG, s);
    for (uint8_t i = 0; i < n; i++)
        if (!(bad & action_bit(mv[i])))
            return false;
    return true;
}

/* Variants carry and onward: whether S is on the target with three or more sensors
 * seeing the line, which a narrow line covers only where a segment lies across the
 * row, at a corner. */
static bool across(uint16_t s)
{
    return target(s) && popcount8(seen_mask((uint8_t)s)) >= 3;
}

/* Variant carry: in a state on the target where three or more sensors see the line,
 * the pivot driven at the last tick is drawn first among the untried moves (0: none).
 * The row is on a segment that lies across it, at a corner, and the pivot that
 * brought it there is following the turn: F would drive across the segment. */
static uint8_t carry(uint16_t s, const uint8_t *fresh, uint8_t k)
{
    if (!on(FEAT_CARRY) || !across(s))
        return 0;
    uint8_t turn = st.last_action;
    return if_untried(turn == ACT_L || turn == ACT_R ? turn : 0, fresh, k);
}

/* Variant onward: whether the pivot a rule drove at the last tick goes on into S, a
 * state on the target where three or more sensors see the line and no rule answers,
 * as that rule's move (not where it has a (-)example).  The turn the knowledge base
 * chose is sweeping the row over a corner's segment: S is a state on its way. */
static bool onward(uint16_t s)
{
    uint8_t turn = st.last_action;
    return on(FEAT_ONWARD) && st.last_by_rule && (turn == ACT_L || turn == ACT_R) && across(s)
           && !(exact_bits(SIGN_NEG, s) & action_bit(turn));
}

/* Variant astern: lost after the line was seen, B is drawn first among the untried
 * moves. */
static bool astern(uint16_t s, const uint8_t *fresh, uint8_t k)
{
    if (!on(FEAT_ASTERN) || !st.sighted || (uint8_t)s != LINE_LOST)
        return false;
    for (uint8_t i = 0; i < k; i++)
        if (fresh[i] == ACT_B)
            return true;
    return false;
}

/* Variant seek: in a state off the target with the line on one half of the row only,
 * the pivot toward that half is drawn first among the untried moves (0: none).  F
 * there drives off the line, and its patient hold runs out at home. */
static uint8_t seek(uint16_t s, const uint8_t *fresh, uint8_t k)
{
    if (!on(FEAT_SEEK) || target(s))
        return 0;
    uint8_t seen = seen_mask((uint8_t)s);
    uint8_t turn = within_half(seen, LEFT_HALF) ? ACT_L : within_half(seen, RIGHT_HALF) ? ACT_R : 0;
    return if_untried(turn, fresh, k);
}

static uint8_t draw(uint16_t s)
{
    uint8_t n;
    const uint8_t *mv = moves_of(s, &n);
    uint8_t pick[4], k = 0;
    if (on(FEAT_UNTRIED) && learner.mode == MODE_LEARN_RL) {
        uint8_t tried = exact_bits(SIGN_POS, s) | exact_bits(SIGN_NEG, s);
        for (uint8_t i = 0; i < n; i++)
            if (!(tried & action_bit(mv[i])))
                pick[k++] = mv[i];
        uint8_t turn = toward(s, pick, k);
        if (!turn)
            turn = seek(s, pick, k);
        if (!turn)
            turn = carry(s, pick, k);
        if (turn)
            return turn;
        if (ahead(s, pick, k))
            return ACT_F;
        if (astern(s, pick, k))
            return ACT_B;
        if (k)
            return pick[rng_below(k)];
    }
    uint8_t invalid = invalid_bits(s);
    if (on(FEAT_SPENT) && spent(s, mv, n, invalid))
        invalid = 0;  /* every move judged bad here: none is known better, all are drawn */
    k = 0;
    for (uint8_t i = 0; i < n; i++)
        if (!(invalid & action_bit(mv[i])))
            pick[k++] = mv[i];
    if (!k) {
        for (uint8_t i = 0; i < n; i++)
            pick[i] = mv[i];
        k = n;
    }
    if (on(FEAT_EAGER) && target(s))
        for (uint8_t i = 0; i < k; i++)
            if (pick[i] == ACT_F)
                return ACT_F;
    return pick[rng_below(k)];
}

static void store(uint8_t sign, uint16_t word, uint8_t rule, uint32_t t_ms, bool report_duplicate)
{
    add_result_t r = kb_add_example(sign, word);
    if (r.duplicate && !report_duplicate)
        return;
    emit_event(t_ms, r.duplicate ? EV_DUPLICATE : EV_EXAMPLE, sign, rule, word);
}

void on_hypothesis(uint8_t sign, uint16_t word)
{
    emit_event(learner.t_ms, EV_HYPOTHESIS, sign, 0, word);
}

void on_retract(uint8_t sign, uint16_t word)
{
    emit_event(learner.t_ms, EV_RETRACTED, sign, 0, word);
}

void on_revise(uint8_t sign, uint16_t word)
{
    emit_event(learner.t_ms, EV_REVISED, sign, 0, word);
}

/* Variants inward, chase and vertex: whether a pivot that left the target (s0 to
 * s1) followed a line turning its way.  On a straight a pivot moves the line across
 * the row the other way, into sight.  inward: s1 still sees it, on the half the pivot
 * turns to only, so it moved the pivot's way, a corner's vertex.  chase: s1 has lost
 * it and s0 saw it on that half only: it ran out past the edge the pivot turns to.
 * vertex: s1 has lost it and s0 saw it under three sensors, two on that half: a
 * corner's vertex, the segment that goes on on that half. */
static bool following_the_turn(uint8_t action, uint16_t s0, uint16_t s1)
{
    if ((uint8_t)s1 == LINE_LOST) {
        uint8_t seen = seen_mask((uint8_t)s0), half = turned_to(action);
        return (on(FEAT_CHASE) && within_half(seen, half))
            || (on(FEAT_VERTEX) && popcount8(seen) == 3 && popcount8(seen & half) == 2);
    }
    return on(FEAT_INWARD) && within_half(seen_mask((uint8_t)s1), turned_to(action));
}

/* Variant grounded: whether P(+) holds an example of the lost state after the line was
 * seen (whatever the other memory pair says), so that the states passed may share a
 * verdict; always true without the switch. */
static bool grounded(void)
{
    if (!on(FEAT_GROUNDED))
        return true;
    uint16_t seen = memory_pair(st.sighted_pair, true);
    uint16_t mask = S_MASK | seen | memory_pair(st.sighted_pair, false);
    const table_t *ex = kb_examples(SIGN_POS);
    for (uint16_t i = 0; i < ex->count; i++)
        if ((WORD_STATE(ex->w[i]) & mask) == (LINE_LOST | seen))
            return true;
    return false;
}

/* Rules 1-4: S changed from s0 to s1 while `action` was held, passing the n states
 * `way` on its way (variant passed): they share rule 2's verdict. */
static void classify(uint16_t s0, uint8_t action, uint16_t s1, uint32_t t_ms, const uint16_t *way, uint8_t n)
{
    bool t0 = target(s0), t1 = target(s1);
    uint8_t rule, sign;
    if (!t0 && t1 && n && grounded()) {
        for (uint8_t i = 0; i < n; i++)
            store(SIGN_POS, make_word(way[i], action), 2, t_ms, true);
    }
    if (!t0) {
        rule = t1 ? 2 : 1;
        sign = t1 ? SIGN_POS : SIGN_NEG;
    } else if (t1) {
        rule = 4;
        sign = SIGN_POS;
    } else {
        rule = 3;
        sign = on(FEAT_STRICT) && !following_the_turn(action, s0, s1) ? SIGN_NEG : SIGN_POS;
    }
    store(sign, make_word(s0, action), rule, t_ms, true);
}

static decision_t send_home(uint32_t t_ms)
{
    st.waiting_home = true;
    learner.homes++;
    emit_home(t_ms);
    return drive(ACT_STOP, SRC_WAITING_HOME);
}

static decision_t rule5(uint32_t t_ms)
{
    store(SIGN_NEG, make_word((uint16_t)st.hold_s, st.hold_action), 5, t_ms, true);
    clear_hold();
    return send_home(t_ms);
}

/* Variant steady: a rule's move off the target is on its way as a draw is, so the
 * same move from the same state gets the same verdict whoever chose it. */
static bool steady(void)
{
    return on(FEAT_STEADY);
}

/* How long a patient hold may be on its way to the target (ms): the timeout, or half
 * of it with variant brief (a pivot the wrong way that circles round to the line takes
 * longer: it is no way back to it). */
static uint16_t brief(void)
{
    return on(FEAT_BRIEF) ? (uint16_t)(st.cfg->timeout_ms / 2) : st.cfg->timeout_ms;
}

/* Variant away: whether S lost the line while the hold pivoted away from it (R from a
 * state where only sensors 1 and 2 saw it, L from one of 3 and 4 only): the line went
 * out past that edge, and the pivot meets it again only from the other, turned round. */
static bool lost_turning_away(uint16_t s)
{
    if (!on(FEAT_AWAY) || (uint8_t)s != LINE_LOST)
        return false;
    return within_half(seen_mask((uint8_t)st.hold_s), turned_from(st.hold_action));
}

/* Variant patient: a draw that left one off-target state for another is still on its
 * way (variant steady: a rule's move too; variant away: not a pivot that lost the line
 * it turned away from). */
static bool on_the_way(uint16_t s, bool random_hold)
{
    return on(FEAT_PATIENT) && (random_hold || steady()) && !target(s) && !target((uint16_t)st.hold_s)
        && !lost_turning_away(s);
}

/* Variant fleeting: whether the rule's move held in hold_s ended too soon to be
 * judged: under FLEETING_MS, with two or more sensors seeing the line there. */
static bool fleeting(bool random_hold, uint32_t t_ms)
{
    return on(FEAT_FLEETING) && !random_hold && age_below(t_ms, st.hold_t0, FLEETING_MS)
        && popcount8(seen_mask((uint8_t)st.hold_s)) >= 2;
}

/* Variant crossing_hold: true when a crossing segment decides the side now. */
static bool crossed_held(uint8_t seen, bool lost_valid, uint32_t lost_t0)
{
    uint8_t before = st.last_seen & SEEN_BITS, flags = st.last_seen & (uint8_t)~SEEN_BITS;
    if (lost_valid && learner.t_ms >= lost_t0 && learner.t_ms - lost_t0 > CROSSING_GAP_MS)
        before = 0;
    if (flags & SIDE_HELD) {
        /* Leaving the segment, the row sweeps off it towards the side it came from:
         * those patterns say nothing until one puts the line on the held side. */
        if (popcount8(seen) > 2 || side_of(seen) == other(st.line_side)) {
            st.last_seen = seen | SIDE_HELD;
            return true;
        }
        flags = 0;
    }
    st.last_seen = seen;
    bool narrow = before != 0 && popcount8(before) <= 2;
    if (seen == 0x0F && (narrow || flags)) {
        if (flags) {
            st.line_side = (flags & GREW_L) ? ACT_L : ACT_R;
        } else {
            uint8_t side = side_of(before);
            st.line_side = other(side ? side : st.line_side);
        }
        st.last_seen = seen | SIDE_HELD;
        return true;
    }
    if (narrow && popcount8(seen) == 3) {
        /* The row met the segment tilted: the side the line grew on is the segment's. */
        uint8_t grown = grown_side(before, seen);
        if (grown)
            st.last_seen = seen | (grown == ACT_L ? GREW_L : GREW_R);
    }
    return false;
}

/* Variant recover: remember on which side of the robot the line is. */
static void note_side(uint8_t s)
{
    bool lost_valid = st.lost_valid;
    uint32_t lost_t0 = st.lost_t0;
    st.lost_valid = false;
    uint8_t seen = seen_mask(s);
    if (on(FEAT_HOLD)) {
        if (crossed_held(seen, lost_valid, lost_t0))
            return;
    } else if (on(FEAT_CROSSING)) {
        uint8_t before = st.last_seen;
        st.last_seen = seen;
        if (seen == 0x0F && before && popcount8(before) <= 2) {
            st.line_side = other(st.line_side);
            return;
        }
    }
    if (on(FEAT_WIDE) && (seen & (uint8_t)(seen - 1)) == 0)
        return;  /* one sensor alone may be the edge of a line the row has crossed */
    uint8_t side = side_of(seen);
    if (side)
        st.line_side = side;
}

static decision_t recover(uint32_t t_ms, bool learning)
{
    if (!st.lost_valid) {
        st.lost_valid = true;
        st.lost_t0 = t_ms;
    } else if (learning && !age_below(t_ms, st.lost_t0, st.cfg->timeout_ms)) {
        st.lost_valid = false;  /* the turn did not find the line: nothing is learned of it */
        return send_home(t_ms);
    }
    return drive(st.line_side, SRC_RANDOM);
}

/* Variant settle: the move held until the last tick's change of S is judged now, by the
 * state S settled in: the one it changed to if S is still that, else this tick's S, and
 * then the move begun in the one-tick state is not judged (a passage). */
static void settle(uint16_t s, uint32_t t_ms, bool learning)
{
    uint16_t held_s = (uint16_t)st.passing_s, changed_to = st.passing_to;
    uint8_t action = st.passing_action;
    clear_passing();
    if (!learning)
        return;
    if (s == changed_to) {
        classify(held_s, action, changed_to, t_ms, st.passing_way, st.passing_way_n);
        return;
    }
    classify(held_s, action, s, t_ms, st.passing_way, st.passing_way_n);
    if (st.hold_s == (int16_t)changed_to)
        clear_hold();
}

static void hold(uint16_t s, uint8_t action, uint32_t t_ms, uint8_t source)
{
    st.hold_s = (int16_t)s;  /* a state is 12 bits: it fits */
    st.hold_action = action;
    st.hold_t0 = t_ms;
    st.hold_source = source;
    st.way_n = 0;
}

/* Variant passed: note S, passed by the hold on its way, if the line is on the half
 * its pivot turns to only there. */
static void pass(uint16_t s)
{
    if (!on(FEAT_PASSED) || st.way_n >= MM_PASSED_STATES
        || !within_half(seen_mask((uint8_t)s), turned_to(st.hold_action)))
        return;
    for (uint8_t i = 0; i < st.way_n; i++)
        if (st.way[i] == s)
            return;
    st.way[st.way_n++] = s;
}

/* What the memory pairs and the reflex keep from earlier ticks (sensors only). */
static void remember(uint8_t sensors)
{
    if (sensors != LINE_LOST)
        st.sighted = true;
    if ((on(FEAT_RECOVER) || st.side_pair) && sensors != LINE_LOST)
        note_side(sensors);
    else if (on(FEAT_HOLD))
        st.last_seen &= SEEN_BITS;  /* a hold ends with the line lost; the last pattern stays */
    else if (on(FEAT_CROSSING))
        st.last_seen = 0;
}

decision_t learner_on_sensors(uint32_t t_ms, const uint16_t adc[4])
{
    learner.t_ms = t_ms;
    uint8_t sensors = sensors_update(adc);
    uint8_t mode = learner.mode;
    uint16_t timeout = st.cfg->timeout_ms;
    if (mode == MODE_IDLE || mode == MODE_LEARN_TEACHER)
        return drive(ACT_STOP, SRC_IDLE);
    if (st.waiting_home)
        return drive(ACT_STOP, SRC_WAITING_HOME);
    bool learning = mode == MODE_LEARN_RL;
    remember(sensors);
    if (learning && st.approaching) {
        if (!st.lost_valid) {
            st.lost_valid = true;
            st.lost_t0 = t_ms;
        }
        if (sensors == LINE_LOST && age_below(t_ms, st.lost_t0, timeout))
            return drive(ACT_F, SRC_RANDOM);
        st.approaching = false;  /* the line is in sight (or F did not find it): learning starts */
        st.lost_valid = false;
    }
    bool lost = sensors == LINE_LOST;
    uint16_t s = sensors | memory();  /* from here on S is the whole state, memory pairs included */
    if (st.passing_s >= 0)
        settle(s, t_ms, learning);
    if (st.hold_s >= 0) {
        bool random_hold = st.hold_source == SRC_RANDOM;
        bool judged = learning && (random_hold || on(FEAT_CLOSED));
        if ((int16_t)s != st.hold_s && on_the_way(s, random_hold)) {
            if (age_below(t_ms, st.hold_t0, brief())) {
                pass(s);
                return drive(st.hold_action, st.hold_source);
            }
            if (judged)
                return rule5(t_ms);  /* the timeout ran out on the way to the target */
            clear_hold();
        } else if ((int16_t)s != st.hold_s) {
            if (fleeting(random_hold, t_ms)) {
                /* a passage, not an outcome: the rule's move had no time to act */
            } else if (judged && on(FEAT_SETTLE)) {
                st.passing_s = st.hold_s;  /* judged next tick, by the state S settles in */
                st.passing_action = st.hold_action;
                st.passing_to = s;
                st.passing_way_n = st.way_n;
                for (uint8_t i = 0; i < st.way_n; i++)
                    st.passing_way[i] = st.way[i];
            } else if (judged) {
                classify((uint16_t)st.hold_s, st.hold_action, s, t_ms, st.way, st.way_n);
            }
            clear_hold();
        } else if (!age_below(t_ms, st.hold_t0, timeout) && (random_hold || on(FEAT_CLOSED))) {
            if (judged && on(FEAT_GOAL) && target(s)) {
                /* The goal held for the whole timeout: the action is good here. */
                store(SIGN_POS, make_word(s, st.hold_action), 4, t_ms, true);
                st.hold_t0 = t_ms;
                return drive(st.hold_action, st.hold_source);
            }
            if (judged)
                return rule5(t_ms);
            clear_hold();  /* work mode: draw again, nobody to send home */
        } else if (random_hold) {
            return drive(st.hold_action, SRC_RANDOM);
        }
    }
    if (on(FEAT_RECOVER) && lost)
        return recover(t_ms, learning);
    uint8_t action = decide(s);
    if (action) {
        if (on(FEAT_CLOSED) && (st.hold_s < 0 || st.hold_action != action))
            hold(s, action, t_ms, SRC_HYPOTHESIS);  /* a rule's outcome is judged too */
        return drive(action, SRC_HYPOTHESIS);
    }
    if (on(FEAT_ALWAYS) || (on(FEAT_ANALOGY) && mode == MODE_WORK)) {
        action = nearest(s);
        if (action) {
            if (on(FEAT_CLOSED) && learning)
                hold(s, action, t_ms, SRC_HYPOTHESIS);
            return drive(action, SRC_HYPOTHESIS);
        }
    }
    if (learning && onward(s)) {
        hold(s, st.last_action, t_ms, SRC_HYPOTHESIS);  /* judged as the rule's move it is */
        return drive(st.last_action, SRC_HYPOTHESIS);
    }
    learner.unknown_states++;
    action = draw(s);
    hold(s, action, t_ms, SRC_RANDOM);
    return drive(action, SRC_RANDOM);
}

decision_t learner_on_teach(uint32_t t_ms, const uint16_t adc[4], uint8_t action)
{
    learner.t_ms = t_ms;
    uint8_t sensors = sensors_update(adc);
    remember(sensors);
    uint16_t s = sensors | memory();
    if (action != ACT_STOP)
        store(SIGN_POS, make_word(s, action), 0, t_ms, false);  /* report only news */
    return drive(action, SRC_TEACHER);
}

"""The DJSM runtime of DESIGN section 4: decide, hold, classify.

What follows is variant ``paper``; the other variants switch on the ideas of
:mod:`firmware_model.variants` (docs/djsm.md, Variants).  Per SENSORS frame (one
control tick):

* a (+)hypothesis embedded in S gives the action (source HYPOTHESIS); several with
  different actions are settled by the config's conflict policy;
* otherwise S is an unknown state: actions of embedded (-)hypotheses are invalid, one
  of the rest is drawn with the seeded RNG (source RANDOM) and held until S changes
  or the timeout runs out; then, in reinforcement mode, the example (S, C) is
  classified by rules 1-5 with the target function T and stored.
* rule 5 (S unchanged at the timeout) also sends HOME and drives nothing (source
  WAITING_HOME) until the host answers HOMED.

Time is the ``t_ms`` of the frames (the robot's clock as the host stamps it), so a
run is decided by its frames alone.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

from protocol import (
    Action,
    ConflictPolicy,
    Drive,
    Event,
    EventKind,
    FirmwareConfig,
    Home,
    HomeReason,
    Message,
    Mode,
    Sign,
    Source,
)
from protocol.words import (C_BITS, C_MASK, S_MASK, STATE_MASK, action_bit, make_word, memory_pair, seen_mask,
                            sensor_vector, word_action)

from .knowledge import KnowledgeBase
from .memory_map import PASSED_STATES
from .rng import XorShift32
from .sensing import LineSensors
from .variants import features_of

Emit = Callable[[Message], None]

#: No pending example.
NONE = -1
#: S when no sensor sees the line.
LINE_LOST = sensor_vector((False, False, False, False))


#: Variant crossing_hold: a loss of sight up to this long keeps the last pattern seen.
#: An edge sensor flickers on and off while the robot follows the line's edge; the
#: robot (about 0.15 m/s) covers 1.5 cm, less than the line's width, in this time.
CROSSING_GAP_MS = 100
#: Variant fleeting: a rule's move held less than this in a state where two or more
#: sensors see the line is not judged.  The robot (about 0.15 m/s) covers 9 mm in this
#: time and a pivot swings the row less, while two sensors see a 2 cm line only with
#: the row well on it: a move cannot lose it so soon, the state was a passage.
FLEETING_MS = 60
# Variant crossing_hold: the bits of the "last S" byte above the four seen bits.
_SEEN_BITS = 0b1111
_SIDE_HELD = 0x10  # the side came from a crossing and is held until the row is off it
_GREW_L = 0x20  # the line grew from at most two sensors to three, on the left
_GREW_R = 0x40  # ... on the right
#: The seen mask's bits of the inner sensors, 2 and 3 (bit k-1: sensor k).
_INNER = 0b0110
#: Variants away, inward, chase, vertex and seek: the seen mask's bits of the row's left half
#: (sensors 1, 2) and right half (3, 4).
_LEFT_HALF = 0b0011
_RIGHT_HALF = 0b1100


#: The half of the row a pivot turns to (inward, chase) and the one it turns away from (away).
_TURNED_TO = {Action.L: _LEFT_HALF, Action.R: _RIGHT_HALF}
_TURNED_FROM = {Action.L: _RIGHT_HALF, Action.R: _LEFT_HALF}
#: The moves that turn the robot about its axle (variants carry and onward).
_PIVOTS = (Action.L, Action.R)


def _within_half(seen: int, half: int) -> bool:
    """Whether the seen mask has the line in that half of the row only; False for no
    half (F, B) and for a line out of sight."""
    return bool(half and seen) and not seen & ~half


def _popcount(x: int) -> int:
    return bin(x).count("1")


def _other(side: int) -> int:
    return Action.L if side == Action.R else Action.R


def _grown_side(before: int, seen: int) -> int:
    """L or R when every sensor newly seeing is on that side of those that saw, else 0."""
    new = seen & ~before
    if new < (before & -before):
        return Action.L  # bit k-1 is sensor k, and sensor 1 is leftmost
    if new & ((1 << before.bit_length()) - 1) == 0:
        return Action.R
    return 0


def _side_of(seen: int) -> int:
    """The side (L or R) on which a seen mask puts the line, 0 when it says nothing."""
    outer, inner = seen & 0b1001, seen & 0b0110
    # An outer sensor says more than an inner one: the line is further that way.
    # Both or neither of a pair seeing says nothing of the side.
    if outer in (0b0001, 0b1000):
        return Action.L if outer == 0b0001 else Action.R
    if inner in (0b0010, 0b0100):
        return Action.L if inner == 0b0010 else Action.R
    return 0


class Learner:
    """Mode machine and DJSM decision/classification over one knowledge base."""

    def __init__(self, config: FirmwareConfig, kb: KnowledgeBase, emit: Emit) -> None:
        self.kb = kb
        self.emit = emit
        self.truth_table = config.target_table
        self.timeout_ms = config.timeout_ms
        self.conflict = config.conflict
        self.pwm: Sequence[tuple[int, int]] = ((0, 0), *config.pwm)  # index = Action
        self.sensors = LineSensors(config.threshold_on, config.threshold_off)
        self.rng = XorShift32(config.seed)
        features = features_of(config.features)
        self.moves = features.moves
        self.lost_moves = features.lost_moves
        self.closed = features.closed
        self.keep_goal = features.keep_goal
        self.strict = features.strict
        self.analogy = features.analogy
        self.patient = features.patient
        self.approach = features.approach
        self.recover = features.recover
        self.eager = features.eager
        self.cases = features.cases
        self.untried = features.untried
        self.neg_cases = features.neg_cases
        self.wide_side = features.wide_side
        self.crossing = features.crossing
        self.crossing_hold = features.crossing_hold
        self.exact = features.exact
        self.steady = features.steady
        self.brief = features.brief
        self.ahead = features.ahead
        self.astern = features.astern
        self.central = features.central
        self.settle = features.settle
        self.spent = features.spent
        self.toward = features.toward
        self.fleeting = features.fleeting
        self.away = features.away
        self.inward = features.inward
        self.chase = features.chase
        self.vertex = features.vertex
        self.seek = features.seek
        self.blind = features.blind
        self.passed = features.passed
        self.grounded = features.grounded
        self.carry = features.carry
        self.onward = features.onward
        #: The move driven at the last tick (variant carry; 0: none since the mode began),
        #: and whether the knowledge base chose it (variant onward).
        self.last_action = 0
        self.last_by_rule = False
        #: Variant passed: the states the hold passed on its way to the target, with the
        #: line on the half its pivot turns to only (at most PASSED_STATES).
        self.on_way: list[int] = []
        #: Variant settle: a judgement waiting for the tick after a change of S,
        #: (S held, its move, the S it changed to, the states it passed); None when none waits.
        self.passing: tuple[int, int, int, tuple[int, ...]] | None = None
        #: Where each memory pair sits in the state (0: the variant has no such pair).
        self.side_pair = features.memory.index("side") + 1 if "side" in features.memory else 0
        self.sighted_pair = features.memory.index("sighted") + 1 if "sighted" in features.memory else 0
        #: The side of the line is tracked by the reflex or for the memory pair.
        self.track_side = self.recover or bool(self.side_pair)
        #: Memory pair sighted: the line was in sight since home or the start of the mode.
        self.sighted = False
        #: Variant crossing: which sensors saw the line at the last tick (0: none); with
        #: crossing_hold, also what the crossing noted (the bits above the four).
        self.last_seen = 0
        #: Variant recover: the turn towards where the line was last seen.
        self.line_side = Action.R
        self.mode = int(config.boot_mode)
        self.approaching = self.approach and self.mode == Mode.LEARN_RL
        #: When the robot lost sight of the line: the start of the approach from home, or
        #: (variant recover) of the lost state; NONE while a sensor sees the line.
        self.lost_t0 = NONE
        #: The last answer of the knowledge base (:meth:`answer`) and what it was given for.
        self._answer_key: tuple[int, int, int, int, int, int] | None = None
        self._answer_value = (0, False)
        self.unknown_states = 0
        self.homes = 0
        self.last_t_ms = NONE
        self.t_ms = 0
        self._clear_hold()
        self.waiting_home = False
        kb.on_hypothesis = self._hypothesis_added
        kb.on_retract = self._hypothesis_retracted
        kb.on_revise = self._example_revised

    # --- mode -------------------------------------------------------------------

    def set_mode(self, mode: int, t_ms: int) -> None:
        self.mode = mode
        self._clear_hold()
        self.passing = None
        self.approaching = self.approach and mode == Mode.LEARN_RL
        self.lost_t0 = NONE
        self.line_side = Action.R  # each start of work mode knows only what it sees
        self.last_seen = 0
        self.sighted = False
        self.waiting_home = False
        self.last_action = 0
        self.last_by_rule = False
        self.emit(Event(t_ms, EventKind.MODE, 0, mode, 0))

    def homed(self) -> None:
        """The host has put the robot back home (rule 5 is over)."""
        self.waiting_home = False
        self._clear_hold()
        self.passing = None
        self.approaching = self.approach
        self.lost_t0 = NONE
        self.last_seen = 0
        self.sighted = False

    def _hold(self, s: int, action: int, t_ms: int, source: int) -> None:
        """Hold ``action``, begun in S, until S changes or the timeout (it has passed nothing yet)."""
        self.hold_s, self.hold_action, self.hold_t0, self.hold_source = s, action, t_ms, source
        self.on_way = []

    def _clear_hold(self) -> None:
        self.hold_s = NONE
        self.hold_action = 0
        self.hold_t0 = 0
        self.hold_source = Source.RANDOM

    # --- ticks ------------------------------------------------------------------

    def on_sensors(self, t_ms: int, adc: Sequence[int]) -> Drive:
        """One control tick in modes idle, reinforcement and work.

        The paper's path: judge the move held since the last change of S (rules 1-5),
        then an embedded (+)hypothesis decides, else a random draw.  Each idea of the
        improved variants is a method named after its feature."""
        self.t_ms = t_ms
        s = self.sensors.update(adc)
        mode = self.mode
        if mode == Mode.IDLE or mode == Mode.LEARN_TEACHER:
            return self._drive(t_ms, Action.STOP, Source.IDLE)
        if self.waiting_home:
            return self._drive(t_ms, Action.STOP, Source.WAITING_HOME)
        learning = mode == Mode.LEARN_RL
        self._remember(s)
        if learning and self.approaching:
            drive = self._approach(t_ms, s)
            if drive is not None:
                return drive
        lost = s == LINE_LOST
        if self.side_pair or self.sighted_pair:
            s |= self._memory()  # from here on S is the whole state, memory pairs included
        if self.passing is not None:
            passing, self.passing = self.passing, None
            self._settle(passing, s, t_ms, learning)
        if self.hold_s != NONE:
            drive = self._judge_hold(s, t_ms, learning)
            if drive is not None:
                return drive
        if self.recover and lost:
            return self._recover(t_ms, learning)
        action, embedded = self.answer(s)
        if action:
            if self.closed and (embedded and (self.hold_s == NONE or self.hold_action != action)
                                or not embedded and learning):
                self._closed(s, action, t_ms)
            return self._drive(t_ms, action, Source.HYPOTHESIS)
        if learning and self._onward(s):
            self._closed(s, self.last_action, t_ms)
            return self._drive(t_ms, self.last_action, Source.HYPOTHESIS)
        self.unknown_states += 1
        action = self.draw(s)
        self._hold(s, action, t_ms, Source.RANDOM)
        return self._drive(t_ms, action, Source.RANDOM)

    def _approach(self, t_ms: int, s: int) -> Drive | None:
        """Variant ``approach``: from home, F until the line is in sight (or the timeout);
        None once learning starts."""
        if self.lost_t0 == NONE:
            self.lost_t0 = t_ms
        if s == LINE_LOST and t_ms - self.lost_t0 < self.timeout_ms:
            return self._drive(t_ms, Action.F, Source.RANDOM)
        self.approaching = False  # the line is in sight (or F did not find it): learning starts
        self.lost_t0 = NONE
        return None

    def _judge_hold(self, s: int, t_ms: int, learning: bool) -> Drive | None:
        """The move held since S was ``hold_s``: judged when S changes (rule 1-3) or the
        timeout runs out (rule 5), kept on otherwise; None when this tick decides anew.

        A draw is held and judged (the paper); a rule's move too with ``closed``; a hold
        on its way from one off-target state to another waits (``patient``, ``steady``,
        ``brief``); the goal kept for the whole timeout is good (``goal``)."""
        random_hold = self.hold_source == Source.RANDOM
        judged = learning and (random_hold or self.closed)
        if s != self.hold_s and self._on_the_way(s, random_hold):
            if t_ms - self.hold_t0 < self._brief():
                self._pass(s)
                return self._drive(t_ms, self.hold_action, self.hold_source)
            # The timeout ran out on the way to the target: rule 5 (work mode: draw again).
            if judged:
                return self._rule5(t_ms)
            self._clear_hold()
        elif s != self.hold_s and self._fleeting(random_hold, t_ms):
            self._clear_hold()  # a passage, not an outcome: the move had no time to act
        elif s != self.hold_s:
            if judged and self.settle:
                self.passing = (self.hold_s, self.hold_action, s, tuple(self.on_way))  # judged next tick
            elif judged:
                self._classify(self.hold_s, self.hold_action, s, t_ms, tuple(self.on_way))
            self._clear_hold()
        elif t_ms - self.hold_t0 >= self.timeout_ms and (random_hold or self.closed):
            if judged and self.keep_goal and self.target(s):
                return self._goal(s, t_ms)
            if judged:
                return self._rule5(t_ms)
            self._clear_hold()  # work mode: draw again, nobody to send home
        elif random_hold:
            return self._drive(t_ms, self.hold_action, Source.RANDOM)
        return None

    def _fleeting(self, random_hold: bool, t_ms: int) -> bool:
        """Variant ``fleeting``: whether the rule's move held in ``hold_s`` ended too soon to
        be judged: under FLEETING_MS, with two or more sensors seeing the line there."""
        return (self.fleeting and not random_hold and t_ms - self.hold_t0 < FLEETING_MS
                and _popcount(seen_mask(self.hold_s)) >= 2)

    def _settle(self, passing: tuple[int, int, int], s: int, t_ms: int, learning: bool) -> None:
        """Variant ``settle``: the move held until the last tick's change of S
        (``passing``) is judged now, by the state S settled in: the one it changed to if S
        is still that, else this tick's S, and then the move begun in the one-tick state
        is not judged."""
        held_s, action, changed_to, way = passing
        if not learning:
            return
        if s == changed_to:
            self._classify(held_s, action, changed_to, t_ms, way)
            return
        self._classify(held_s, action, s, t_ms, way)
        if self.hold_s == changed_to:
            self._clear_hold()  # a passage: its move had one tick to act

    def _pass(self, s: int) -> None:
        """Variant ``passed``: note S, passed by the hold on its way, if the line is on the
        half its pivot turns to only there."""
        if (self.passed and s not in self.on_way and len(self.on_way) < PASSED_STATES
                and _within_half(seen_mask(s), _TURNED_TO.get(self.hold_action, 0))):
            self.on_way.append(s)

    def _goal(self, s: int, t_ms: int) -> Drive:
        """Variant ``goal``: the goal held for the whole timeout: the action is good here."""
        self._store(Sign.POS, make_word(s, self.hold_action), 4, t_ms)
        self.hold_t0 = t_ms
        return self._drive(t_ms, self.hold_action, self.hold_source)

    def _closed(self, s: int, action: int, t_ms: int) -> None:
        """Variant ``closed``: the outcome of a rule's action is judged too: hold it like a draw."""
        self._hold(s, action, t_ms, Source.HYPOTHESIS)

    def _remember(self, s: int) -> None:
        """Keep what the memory pairs and the reflex read from earlier ticks."""
        if s != LINE_LOST:
            self.sighted = True
        if self.track_side and s != LINE_LOST:
            self._note_side(s)
        elif self.crossing_hold:
            self.last_seen &= _SEEN_BITS  # a hold ends with the line lost; the last pattern stays
        elif self.crossing:
            self.last_seen = 0

    def _memory(self) -> int:
        """The state bits of the memory pairs (DESIGN section 4): facts kept from earlier
        ticks, coded like a sensor, ``01`` when the fact holds."""
        bits = 0
        if self.side_pair:
            bits |= memory_pair(self.side_pair, self.line_side == Action.L)
        if self.sighted_pair:
            bits |= memory_pair(self.sighted_pair, self.sighted)
        return bits

    def _on_the_way(self, s: int, random_hold: bool) -> bool:
        """Variant ``patient``: a draw that left one off-target state for another is
        still on its way to the target and is not judged yet (variant ``steady``: a
        rule's move too; variant ``away``: not a pivot that lost the line it turned away from)."""
        return (self.patient and (random_hold or self._steady()) and not self.target(s)
                and not self.target(self.hold_s) and not self._lost_turning_away(s))

    def _lost_turning_away(self, s: int) -> bool:
        """Variant ``away``: whether S lost the line while the hold pivoted away from it.
        A pivot moves the line across the row the other way (R moves it toward sensor 1):
        held from a state where only sensors of one half saw it, a pivot away from that
        half pushes it out past the row's edge, and what it finds after is the line met
        again from the other edge, the robot turned round and heading back."""
        if not self.away or s & S_MASK != LINE_LOST:
            return False
        return _within_half(seen_mask(self.hold_s), _TURNED_FROM.get(self.hold_action, 0))

    def _steady(self) -> bool:
        """Variant ``steady``: a rule's move off the target is on its way as a draw is, so
        the same move from the same state gets the same verdict whoever chose it."""
        return self.steady

    def _brief(self) -> int:
        """How long a patient hold may be on its way to the target (ms): the timeout, or
        half of it with variant ``brief`` (a pivot the wrong way that circles round to
        the line takes longer: it is no way back to it)."""
        return self.timeout_ms // 2 if self.brief else self.timeout_ms

    def _note_side(self, s: int) -> None:
        """Variant ``recover``: remember on which side of the robot the line is."""
        lost_t0, self.lost_t0 = self.lost_t0, NONE
        seen = seen_mask(s)  # bit k-1: sensor k
        if self.crossing_hold:
            if self._crossed_held(seen, lost_t0):
                return
        elif self.crossing:
            before, self.last_seen = self.last_seen, seen
            if seen == 0b1111 and before and _popcount(before) <= 2:
                # A 2 cm line covers two sensors at most: one that covers all four is a
                # segment reaching out from where the line was, to the other side.
                self.line_side = _other(self.line_side)
                return
        if self.wide_side and seen & (seen - 1) == 0:
            return  # one sensor alone may be the edge of a line the row has crossed
        side = _side_of(seen)
        if side:
            self.line_side = side

    def _crossed_held(self, seen: int, lost_t0: int) -> bool:
        """Variant ``crossing_hold``: True when a crossing segment decides the side now
        (``lost_t0``: when the line was lost just before, NONE if it was in sight)."""
        before, flags = self.last_seen & _SEEN_BITS, self.last_seen & ~_SEEN_BITS
        if lost_t0 != NONE and self.t_ms - lost_t0 > CROSSING_GAP_MS:
            before = 0
        if flags & _SIDE_HELD:
            # Leaving the segment, the row sweeps off it towards the side it came from:
            # those patterns say nothing until one puts the line on the held side.
            if _popcount(seen) > 2 or _side_of(seen) == _other(self.line_side):
                self.last_seen = seen | _SIDE_HELD
                return True
            flags = 0
        self.last_seen = seen
        narrow = before != 0 and _popcount(before) <= 2
        if seen == 0b1111 and (narrow or flags):
            if flags:
                self.line_side = Action.L if flags & _GREW_L else Action.R
            else:
                # The segment reaches out from where the line was, to the other side.
                side = _side_of(before)
                self.line_side = _other(side if side else self.line_side)
            self.last_seen = seen | _SIDE_HELD
            return True
        if narrow and _popcount(seen) == 3:
            # The row met the segment tilted: the sensors over it came on before the last
            # one, so the side the line grew on is the side the segment lies on.
            grown = _grown_side(before, seen)
            if grown:
                self.last_seen = seen | (_GREW_L if grown == Action.L else _GREW_R)
        return False

    def _recover(self, t_ms: int, learning: bool) -> Drive:
        """Variant ``recover``: lost, turn towards the line; learning, home after the timeout."""
        if self.lost_t0 == NONE:
            self.lost_t0 = t_ms
        elif learning and t_ms - self.lost_t0 >= self.timeout_ms:
            # The turn did not find the line: nothing is learned of a state without it.
            self.lost_t0 = NONE
            return self._send_home(t_ms)
        return self._drive(t_ms, self.line_side, Source.RANDOM)

    def on_teach(self, t_ms: int, adc: Sequence[int], action: int) -> Drive:
        """Teacher mode: the teacher's action is a (+)example and is driven."""
        self.t_ms = t_ms
        s = self.sensors.update(adc)
        self._remember(s)
        s |= self._memory()
        if action != Action.STOP:
            # Duplicates are the rule here (one TEACH per tick): report only news.
            self._store(Sign.POS, make_word(s, action), 0, t_ms, report_duplicate=False)
        return self._drive(t_ms, action, Source.TEACHER)

    def _drive(self, t_ms: int, action: int, source: int) -> Drive:
        left, right = self.pwm[action]
        self.last_action = action
        self.last_by_rule = source == Source.HYPOTHESIS
        return Drive(t_ms, action, left, right, source)

    # --- DJSM -------------------------------------------------------------------

    def decide(self, s: int) -> int:
        """The action of the embedded (+)hypotheses under the conflict policy, or 0
        (variant ``exact``: first the one action of the (+)examples of exactly S that no
        (-)example of S contradicts; variant ``blind``: in the lost state only the
        hypotheses of the lost state)."""
        if self.exact:
            bits = self._exact_bits(Sign.POS, s) & ~self._exact_bits(Sign.NEG, s)
            if bits and bits & (bits - 1) == 0:
                return word_action(bits)
        best_word = best_rank = 0
        votes = [0, 0, 0, 0, 0]
        embedded = []
        policy = self.conflict
        blind = self.blind and s & S_MASK == LINE_LOST
        for h in self.kb.hypotheses(Sign.POS):
            hs = (h >> C_BITS) & STATE_MASK
            if hs & s != hs:
                continue
            if blind and hs & S_MASK != LINE_LOST:
                continue  # a rule of states with the line in sight says nothing here
            if policy == ConflictPolicy.FIRST:
                return word_action(h)
            if policy == ConflictPolicy.SPECIFIC:
                rank = _popcount(hs)
                if rank > best_rank:
                    best_rank, best_word = rank, h
            elif policy == ConflictPolicy.VOTE:
                a = word_action(h)
                votes[a] += 1
                if not best_word:
                    best_word = h
                embedded.append(a)
            else:
                embedded.append(word_action(h))
        if policy == ConflictPolicy.VOTE and embedded:
            top = max(votes)
            for a in embedded:  # oldest first: ties go to the oldest hypothesis
                if votes[a] == top:
                    return a
        if policy == ConflictPolicy.RANDOM and embedded:
            return embedded[self.rng.below(len(embedded))]
        return word_action(best_word) if best_word else 0

    def answer(self, s: int) -> tuple[int, bool]:
        """What the knowledge base answers in S: (action, True) from the embedded
        (+)hypotheses (:meth:`decide`), else (action, False) from the nearest rule where
        the variant infers one in this mode (``analogy``), else (0, False)."""
        # A robot sits in one state for many ticks, and nothing changes the bases there:
        # the last answer stands while S, the mode and the tables do.  A random conflict
        # policy draws on every tick, so it is asked every time.
        kb = self.kb
        key = (s, self.mode, kb.hypotheses(Sign.POS).stamp, kb.hypotheses(Sign.NEG).stamp,
               kb.examples(Sign.POS).stamp, kb.examples(Sign.NEG).stamp)
        if key == self._answer_key:
            return self._answer_value
        action = self.decide(s)
        value = (action, True)
        if not action:
            inferred = self.analogy == "always" or (self.analogy and self.mode == Mode.WORK)
            value = (self.nearest(s) if inferred else 0, False)
        if self.conflict != ConflictPolicy.RANDOM:
            self._answer_key, self._answer_value = key, value
        return value

    def nearest(self, s: int) -> int:
        """The action of the (+)hypothesis with the fewest sensor literals that S
        contradicts (ties to the oldest), skipping actions S makes invalid unless every
        move is; 0 if P(+) has no hypothesis (variant ``cases``: none answering, the
        nearest (+)example stands in)."""
        invalid = self.invalid_bits(s)
        if all(invalid & action_bit(a) for a in self.moves):
            invalid = 0  # (-)knowledge that rules out everything says nothing here
        action = self._nearest_in(self.kb.hypotheses(Sign.POS), s, invalid)
        if not action and self.cases:
            action = self._nearest_in(self.kb.examples(Sign.POS), s, invalid)
        return action

    def _moves(self, s: int) -> tuple[int, ...]:
        """The moves S may draw: ``lost_moves`` (``retreat``) when no sensor sees the line."""
        return self.lost_moves if s & S_MASK == LINE_LOST and self.lost_moves else self.moves

    @staticmethod
    def _nearest_in(words: Iterable[int], s: int, invalid: int) -> int:
        best_action = 0
        best_distance = 99
        for h in words:
            action = word_action(h)
            if invalid & action_bit(action):
                continue
            hs = (h >> C_BITS) & STATE_MASK
            distance = _popcount(hs & ~s & STATE_MASK)
            if distance < best_distance:
                best_distance, best_action = distance, action
        return best_action

    def invalid_bits(self, s: int) -> int:
        """C bits of the embedded (-)hypotheses: actions that led nowhere before."""
        bits = 0
        for h in self.kb.hypotheses(Sign.NEG):
            hs = (h >> C_BITS) & STATE_MASK
            if hs & s == hs:
                bits |= h & C_MASK
        if self.neg_cases:
            bits |= self._exact_bits(Sign.NEG, s)
        return bits

    def draw(self, s: int) -> int:
        """A uniformly random valid move for an unknown state.

        When every move is invalid the paper is silent; all four are drawn from then,
        so learning can go on (documented in docs/djsm.md).  Variant ``untried``: while
        learning, the moves with no example in exactly S come first.
        """
        moves = self._moves(s)
        if self.untried and self.mode == Mode.LEARN_RL:
            tried = self._exact_bits(Sign.POS, s) | self._exact_bits(Sign.NEG, s)
            fresh = [a for a in moves if not tried & action_bit(a)]
            turn = self._toward(s, fresh) or self._seek(s, fresh) or self._carry(s, fresh)
            if turn:
                return turn
            if self._ahead(s, fresh):
                return Action.F
            if self._astern(s, fresh):
                return Action.B
            if fresh:
                return fresh[self.rng.below(len(fresh))]
        invalid = self.invalid_bits(s)
        if self.spent and self._spent(s, moves, invalid):
            invalid = 0  # every move judged bad here: none is known better, all are drawn
        valid = [a for a in moves if not invalid & action_bit(a)] or list(moves)
        if self.eager and Action.F in valid and self.target(s):
            return Action.F
        return valid[self.rng.below(len(valid))]

    def _ahead(self, s: int, fresh: Sequence[int]) -> bool:
        """Variant ``ahead``: F is drawn first among the untried moves ``fresh`` of a state
        on the target (eager does so only once every move has been tried there); with
        ``central``, only while sensor 2 or 3 sees the line."""
        if self.central and not seen_mask(s) & _INNER:
            return False
        return self.ahead and Action.F in fresh and self.target(s)

    def _spent(self, s: int, moves: Sequence[int], invalid: int) -> bool:
        """Variant ``spent``: whether every move of S is ruled out here, by a (-)hypothesis
        (``invalid``) or a (-)example of exactly S; then all are drawn."""
        bad = invalid | self._exact_bits(Sign.NEG, s)
        return all(bad & action_bit(a) for a in moves)

    def _toward(self, s: int, fresh: Sequence[int]) -> int:
        """Variant ``toward``: the turn toward a lone outer sensor, first among the untried
        moves ``fresh`` of a state on the target (0: none)."""
        if not self.toward or not self.target(s):
            return 0
        seen = seen_mask(s)
        turn = Action.L if seen == 0b0001 else Action.R if seen == 0b1000 else 0
        return turn if turn in fresh else 0

    def _seek(self, s: int, fresh: Sequence[int]) -> int:
        """Variant ``seek``: in a state off the target with the line on one half of the row
        only, the pivot toward that half, first among the untried moves ``fresh`` (0:
        none).  F there drives off the line, and its patient hold runs out at home."""
        if not self.seek or self.target(s):
            return 0
        seen = seen_mask(s)
        turn = (Action.L if _within_half(seen, _LEFT_HALF)
                else Action.R if _within_half(seen, _RIGHT_HALF) else 0)
        return turn if turn in fresh else 0

    def _across(self, s: int) -> bool:
        """Variants ``carry`` and ``onward``: whether S is on the target with three or more
        sensors seeing the line, which a narrow line covers only where a segment lies
        across the row, at a corner."""
        return self.target(s) and _popcount(seen_mask(s)) >= 3

    def _carry(self, s: int, fresh: Sequence[int]) -> int:
        """Variant ``carry``: in a state on the target where three or more sensors see the
        line, the pivot driven at the last tick, first among the untried moves ``fresh``
        (0: none).  The row is on a segment that lies across it, at a corner, and the pivot
        that brought it there is following the turn: F would drive across the segment."""
        if not self.carry or not self._across(s):
            return 0
        turn = self.last_action
        return turn if turn in _PIVOTS and turn in fresh else 0

    def _onward(self, s: int) -> bool:
        """Variant ``onward``: whether the pivot a rule drove at the last tick goes on into
        S, a state on the target where three or more sensors see the line and no rule
        answers, as that rule's move (not where it has a (-)example).  The turn the
        knowledge base chose is sweeping the row over a corner's segment: S is a state on
        its way, not one to draw in."""
        turn = self.last_action
        return (self.onward and self.last_by_rule and turn in _PIVOTS and self._across(s)
                and not self._exact_bits(Sign.NEG, s) & action_bit(turn))

    def _astern(self, s: int, fresh: Sequence[int]) -> bool:
        """Variant ``astern``: lost after the line was seen, B is drawn first among the
        untried moves ``fresh``: backing up retraces the way the line was lost, where a
        pivot may circle round onto the line heading back (and be judged good)."""
        return self.astern and self.sighted and s & S_MASK == LINE_LOST and Action.B in fresh

    def _exact_bits(self, sign: int, s: int) -> int:
        """C bits of the ``sign`` examples stored for exactly S."""
        bits = 0
        for w in self.kb.examples(sign):
            if (w >> C_BITS) & STATE_MASK == s:
                bits |= w & C_MASK
        return bits

    def target(self, s: int) -> bool:
        return bool((self.truth_table >> seen_mask(s)) & 1)

    def _classify(self, s0: int, action: int, s1: int, t_ms: int, way: Sequence[int] = ()) -> None:
        """Rules 1-4: S changed from s0 to s1 while ``action`` was held, passing the
        states ``way`` on its way (variant ``passed``): they share rule 2's verdict."""
        t0, t1 = self.target(s0), self.target(s1)
        if not t0 and t1 and way and self._grounded():
            for passed in way:
                self._store(Sign.POS, make_word(passed, action), 2, t_ms)
        if not t0:
            rule, sign = (2, Sign.POS) if t1 else (1, Sign.NEG)
        elif t1:
            rule, sign = 4, Sign.POS
        else:
            bad = self.strict and not self._following_the_turn(action, s0, s1)
            rule, sign = 3, Sign.NEG if bad else Sign.POS
        self._store(sign, make_word(s0, action), rule, t_ms)

    def _grounded(self) -> bool:
        """Variant ``grounded``: whether P(+) holds an example of the lost state after the
        line was seen (whatever the other memory pair says), so that the states passed
        may share a verdict; always True without the switch."""
        if not self.grounded:
            return True
        seen = memory_pair(self.sighted_pair, True)
        mask = S_MASK | seen | memory_pair(self.sighted_pair, False)
        return any((w >> C_BITS) & mask == LINE_LOST | seen for w in self.kb.examples(Sign.POS))

    def _following_the_turn(self, action: int, s0: int, s1: int) -> bool:
        """Variants ``inward``, ``chase`` and ``vertex``: whether a pivot that left the
        target (from S0 to S1) followed a line turning its way.  On a straight a pivot
        moves the line across the row the other way (L toward sensor 4), into sight.
        ``inward``: S1 still sees the line, on the half the pivot turns to only (L:
        sensors 1 and 2, R: 3 and 4), so the line moved the pivot's way, a corner's
        vertex.  ``chase``: S1 has lost it, and S0 saw it on that half only: it ran out
        past the edge the pivot turns to, as at a vertex the row has passed.
        ``vertex``: S1 has lost it, and S0 saw it under three sensors, two on that half:
        the row lay on a corner's vertex, the segment that goes on on that half."""
        half = _TURNED_TO.get(action, 0)
        if s1 & S_MASK == LINE_LOST:
            seen = seen_mask(s0)
            return (self.chase and _within_half(seen, half)
                    or self.vertex and _popcount(seen) == 3 and _popcount(seen & half) == 2)
        return self.inward and _within_half(seen_mask(s1), half)

    def _rule5(self, t_ms: int) -> Drive:
        self._store(Sign.NEG, make_word(self.hold_s, self.hold_action), 5, t_ms)
        self._clear_hold()
        return self._send_home(t_ms)

    def _send_home(self, t_ms: int) -> Drive:
        self.waiting_home = True
        self.homes += 1
        self.emit(Home(t_ms, HomeReason.TIMEOUT))
        return self._drive(t_ms, Action.STOP, Source.WAITING_HOME)

    def _store(self, sign: int, word: int, rule: int, t_ms: int, report_duplicate: bool = True) -> None:
        result = self.kb.add_example(sign, word)
        if result.duplicate and not report_duplicate:
            return
        kind = EventKind.DUPLICATE if result.duplicate else EventKind.EXAMPLE
        self.emit(Event(t_ms, kind, sign, rule, word))

    def _hypothesis_added(self, sign: int, word: int) -> None:
        self.emit(Event(self.t_ms, EventKind.HYPOTHESIS, sign, 0, word))

    def _hypothesis_retracted(self, sign: int, word: int) -> None:
        self.emit(Event(self.t_ms, EventKind.RETRACTED, sign, 0, word))

    def _example_revised(self, sign: int, word: int) -> None:
        self.emit(Event(self.t_ms, EventKind.REVISED, sign, 0, word))

/* Fact bases, hypotheses, the incremental closure and the JSM ban, in the order of
 * firmware_model/knowledge.py: the same tables in the same order give the same words. */
#include "avr_config.h"
#include "kb.h"

/* Every config the budget check accepts fits: 16 + 2 * words + 4 <= 384 bytes. */
static uint16_t pool[MM_TABLE_POOL_WORDS];
table_t kb_tables[4];
bool kb_ban;
bool kb_revise;

void kb_init(const uint16_t capacity[4], bool ban, bool revise)
{
    uint16_t *next = pool;
    for (uint8_t t = 0; t < 4; t++) {
        kb_tables[t].w = next;
        kb_tables[t].capacity = capacity[t];
        kb_tables[t].count = 0;
        next += capacity[t];
    }
    kb_ban = ban;
    kb_revise = revise;
}

void kb_clear(void)
{
    for (uint8_t t = 0; t < 4; t++)
        kb_tables[t].count = 0;
}

bool table_append(table_t *t, uint16_t word)
{
    if (t->count >= t->capacity)
        return false;
    t->w[t->count++] = word;
    return true;
}

bool table_contains(const table_t *t, uint16_t word)
{
    const uint16_t *p = t->w, *end = t->w + t->count;
    while (p < end)
        if (*p++ == word)
            return true;
    return false;
}

static void table_remove_at(table_t *t, uint16_t i)
{
    /* The order of the rest is kept: it decides ties. */
    for (uint16_t k = i + 1; k < t->count; k++)
        t->w[k - 1] = t->w[k];
    t->count--;
}

/* Same action, and every sensor bit of h set in the example. */
static bool embedded(uint16_t h, uint16_t example)
{
    return (h & WORD_C_MASK) == (example & WORD_C_MASK) && (h & example) == h;
}

static bool embedded_in_any(uint16_t h, const table_t *examples)
{
    const uint16_t *p = examples->w, *end = examples->w + examples->count;
    while (p < end)
        if (embedded(h, *p++))
            return true;
    return false;
}

static void retract_contradicted(uint8_t sign, uint16_t example)
{
    table_t *hyps = kb_hypotheses(sign);
    uint16_t i = 0;
    while (i < hyps->count) {
        uint16_t h = hyps->w[i];
        if (embedded(h, example)) {
            table_remove_at(hyps, i);
            on_retract(sign, h);
        } else {
            i++;
        }
    }
}

/* Variant revise: the word leaves the other sign's examples (they are unique). */
static void remove_example(uint8_t sign, uint16_t word)
{
    table_t *ex = kb_examples(sign);
    for (uint16_t i = 0; i < ex->count; i++)
        if (ex->w[i] == word) {
            table_remove_at(ex, i);
            on_revise(sign, word);
            return;
        }
}

add_result_t kb_add_example(uint8_t sign, uint16_t word)
{
    add_result_t r = {false, false, 0};
    table_t *examples = kb_examples(sign), *hyps = kb_hypotheses(sign);
    if (table_contains(examples, word)) {
        r.duplicate = true;
        return r;
    }
    if (kb_ban)
        retract_contradicted(1 - sign, word);
    if (kb_revise)
        remove_example(1 - sign, word);
    const table_t *counter = kb_ban ? kb_examples(1 - sign) : 0;
    uint8_t hyp_table = sign ? TBL_NEG_HYPOTHESES : TBL_POS_HYPOTHESES;
    /* Examples, then hypotheses; each loop's length is fixed when it starts, so the
     * hypotheses made from the examples are intersected too, those made from
     * hypotheses are not (e & a hypothesis made from e adds nothing new). */
    for (uint8_t src = 0; src < 2; src++) {
        const table_t *source = src ? hyps : examples;
        uint16_t n = source->count;
        for (uint16_t i = 0; i < n; i++) {
            uint16_t h = word & source->w[i];
            if (!(h & WORD_C_MASK) || !WORD_STATE(h) || table_contains(hyps, h))
                continue;
            if (counter && embedded_in_any(h, counter))
                continue;
            if (table_append(hyps, h)) {
                on_hypothesis(sign, h);
            } else {
                r.lost++;
                on_table_full(hyp_table, h);
            }
        }
    }
    if (!table_append(examples, word)) {
        r.lost++;
        on_table_full(sign ? TBL_NEG_EXAMPLES : TBL_POS_EXAMPLES, word);
        return r;
    }
    r.stored = true;
    return r;
}

bool kb_add_hypothesis(uint8_t sign, uint16_t word)
{
    table_t *hyps = kb_hypotheses(sign);
    return table_contains(hyps, word) || table_append(hyps, word);
}

/* The DJSM knowledge base (firmware_model/knowledge.py, tables.py): four fixed
 * tables carved at boot out of one static pool, never grown afterwards. */
#ifndef KB_H
#define KB_H

#include <stdbool.h>
#include <stdint.h>

#define WORD_C_MASK 0x000F
/* The sensor part of a word (the paper's 8 bits) and its whole state: the sensors and,
 * above them, the memory pairs of variants with memory (protocol/words.py). */
#define WORD_S(w)     ((uint8_t)((w) >> 4))
#define WORD_STATE(w) ((uint16_t)((w) >> 4))

typedef struct {
    uint16_t *w;
    uint16_t capacity;
    uint16_t count;
} table_t;

/* Indexed by TBL_*: P(+) examples, P(-) examples, (+) hypotheses, (-) hypotheses. */
extern table_t kb_tables[4];
extern bool kb_ban;
extern bool kb_revise;  /* variant revise: a new example removes its word from the other sign's examples */

typedef struct {
    bool stored;      /* the example went into its fact base */
    bool duplicate;   /* it was already there */
    uint8_t lost;     /* words that did not fit (example or hypotheses) */
} add_result_t;

void kb_init(const uint16_t capacity[4], bool ban, bool revise);
void kb_clear(void);
bool table_append(table_t *t, uint16_t word);
bool table_contains(const table_t *t, uint16_t word);
static inline table_t *kb_examples(uint8_t sign) { return &kb_tables[sign ? 1 : 0]; }
static inline table_t *kb_hypotheses(uint8_t sign) { return &kb_tables[sign ? 3 : 2]; }
/* A unique example, and the incremental closure of its base. */
add_result_t kb_add_example(uint8_t sign, uint16_t word);
/* KB_WRITE into a hypotheses table: stored as given; false when the table is full. */
bool kb_add_hypothesis(uint8_t sign, uint16_t word);

/* What the closure reports, implemented by the runtime and the board. */
void on_hypothesis(uint8_t sign, uint16_t word);
void on_retract(uint8_t sign, uint16_t word);
void on_revise(uint8_t sign, uint16_t word);
void on_table_full(uint8_t table, uint16_t word);

#endif

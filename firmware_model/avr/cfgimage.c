/* Config image checks, in the order and with the codes of FirmwareConfig.from_image
 * and validate(), and the target expression compiler. */
#include <avr/pgmspace.h>
#include <string.h>

#include "avr_config.h"
#include "cfgimage.h"
#include "frame.h"

void image_capacity(const uint8_t *image, uint16_t capacity[4])
{
    for (uint8_t k = 0; k < 4; k++)
        capacity[k] = get_u16(image + IMG_CAPACITY + 2 * k);
}

bool capacity_fits(const uint16_t capacity[4])
{
    uint32_t words = (uint32_t)capacity[0] + capacity[1] + capacity[2] + capacity[3];
    uint32_t kb_copy = MM_KB_HEADER + MM_WORD_BYTES * words + MM_KB_TRAILER;
    if (kb_copy > MM_KB_SLOT_SIZE)
        return false;
    if (MM_RAM_USED_NO_TABLES + MM_WORD_BYTES * words > MM_RAM_TOTAL)
        return false;
    return 2UL * MM_SLOT_SIZE + 2 * kb_copy <= MM_EEPROM_TOTAL;
}

/* --- target expressions -------------------------------------------------------
 * The grammar of protocol/target.py:
 *     expr := term (OR term)*;  term := factor (AND factor)*;
 *     factor := NOT factor | "(" expr ")" | P1..P4 | TRUE | FALSE
 * evaluated on 16-bit truth tables (bit m = T for seen-mask m), with explicit
 * stacks instead of recursion: 40 characters of nested parentheses would take
 * a recursive parser some 300 bytes of the 2 KB of stack. */

enum { TOK_END, TOK_ATOM, TOK_NOT, TOK_AND, TOK_OR, TOK_OPEN, TOK_CLOSE, TOK_BAD };

/* Whitespace as Python's str.isspace() and re's \s see it within ASCII. */
static bool is_space(uint8_t c)
{
    return c == ' ' || (c >= 0x09 && c <= 0x0D) || (c >= 0x1C && c <= 0x1F);
}

static bool is_word(uint8_t c)
{
    return (c >= '0' && c <= '9') || (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
}

static uint8_t upper(uint8_t c)
{
    return (c >= 'a' && c <= 'z') ? (uint8_t)(c - 32) : c;
}

/* A keyword at text[*pos] followed by a word boundary (re's \b). */
static bool keyword(const uint8_t *text, uint8_t len, uint8_t pos, const char *word, uint8_t *end)
{
    uint8_t i = 0;
    while (word[i]) {
        if (pos + i >= len || upper(text[pos + i]) != (uint8_t)word[i])
            return false;
        i++;
    }
    if (pos + i < len && is_word(text[pos + i]))
        return false;
    *end = pos + i;
    return true;
}

static uint8_t next_token(const uint8_t *text, uint8_t len, uint8_t *pos, uint16_t *value)
{
    uint8_t p = *pos, end;
    while (p < len && is_space(text[p]))
        p++;
    if (p >= len) {
        *pos = p;
        return TOK_END;
    }
    uint8_t c = upper(text[p]);
    if (c == 'P' && p + 1 < len && text[p + 1] >= '1' && text[p + 1] <= '4' &&
        !(p + 2 < len && is_word(text[p + 2]))) {
        /* P_k is the table of the masks with bit k-1 set. */
        static const uint16_t sensor_table[4] = {0xAAAA, 0xCCCC, 0xF0F0, 0xFF00};
        *value = sensor_table[text[p + 1] - '1'];
        *pos = p + 2;
        return TOK_ATOM;
    }
    if (keyword(text, len, p, "NOT", &end)) { *pos = end; return TOK_NOT; }
    if (keyword(text, len, p, "AND", &end)) { *pos = end; return TOK_AND; }
    if (keyword(text, len, p, "OR", &end)) { *pos = end; return TOK_OR; }
    if (keyword(text, len, p, "TRUE", &end)) { *pos = end; *value = 0xFFFF; return TOK_ATOM; }
    if (keyword(text, len, p, "FALSE", &end)) { *pos = end; *value = 0; return TOK_ATOM; }
    *pos = p + 1;
    switch (c) {
    case '!': return TOK_NOT;
    case '&': return TOK_AND;
    case '|': return TOK_OR;
    case '(': return TOK_OPEN;
    case ')': return TOK_CLOSE;
    default: return TOK_BAD;
    }
}

#define EXPR_STACK TARGET_TEXT_SIZE  /* one token per character at most */

/* Static, not on the stack: boot and CFG_COMMIT reach here through several calls. */
static uint8_t ops[EXPR_STACK];
static uint16_t vals[EXPR_STACK / 2 + 1];

bool target_compile(const uint8_t *text, uint8_t len, uint16_t *table)
{
    uint8_t nops = 0, nvals = 0, pos = 0;
    bool want_operand = true;
    /* Trailing whitespace is stripped first, as the model's tokenizer does. */
    while (len && is_space(text[len - 1]))
        len--;
    for (;;) {
        uint16_t value = 0;
        uint8_t tok = next_token(text, len, &pos, &value);
        if (tok == TOK_BAD)
            return false;
        if (want_operand) {
            if (tok == TOK_NOT || tok == TOK_OPEN) {
                if (nops >= EXPR_STACK)
                    return false;
                ops[nops++] = tok;
                continue;
            }
            if (tok != TOK_ATOM)
                return false;  /* an operator, ')' or the end where a factor must be */
            vals[nvals++] = value;
        } else {
            if (tok == TOK_AND || tok == TOK_OR || tok == TOK_CLOSE || tok == TOK_END) {
                /* Reduce what binds at least as tightly (AND over OR, left to right). */
                while (nops && (ops[nops - 1] == TOK_AND || (ops[nops - 1] == TOK_OR && tok != TOK_AND))) {
                    uint16_t b = vals[--nvals];
                    uint16_t a = vals[nvals - 1];
                    vals[nvals - 1] = ops[--nops] == TOK_AND ? (a & b) : (a | b);
                }
                if (tok == TOK_END) {
                    if (nops)
                        return false;  /* an unclosed '(' */
                    *table = vals[0];
                    return true;
                }
                if (tok == TOK_CLOSE) {
                    if (!nops || ops[nops - 1] != TOK_OPEN)
                        return false;
                    nops--;
                } else {
                    if (nops >= EXPR_STACK)
                        return false;
                    ops[nops++] = tok;
                    want_operand = true;
                    continue;
                }
            } else {
                return false;  /* a factor where an operator must be */
            }
        }
        /* A factor is complete: the NOTs before it apply now. */
        while (nops && ops[nops - 1] == TOK_NOT) {
            vals[nvals - 1] = (uint16_t)~vals[nvals - 1];
            nops--;
        }
        want_operand = false;
    }
}

/* --- the image ------------------------------------------------------------------ */

static bool features_ok(uint64_t bits)
{
    /* One row per need of a switch: the switch needs at least one of the row's.  In
     * flash: the rows grow with the switches, and RAM is what the part has least of. */
    typedef struct { uint64_t feature, any_of; } need_t;
    static const need_t needs[FEATURE_NEEDS_COUNT] PROGMEM = {FEATURE_NEEDS_TABLE};
    if (bits & ~FEAT_KNOWN_MASK)
        return false;
    for (uint8_t i = 0; i < FEATURE_NEEDS_COUNT; i++) {
        need_t need;
        memcpy_P(&need, &needs[i], sizeof need);
        if ((bits & need.feature) && !(bits & need.any_of))
            return false;
    }
    return true;
}

uint8_t config_parse(const uint8_t *image, uint16_t len, config_t *cfg)
{
    if (len < 7 || get_u32(image + IMG_MAGIC) != CONFIG_MAGIC_U32 || image[IMG_VERSION] != CONFIG_VERSION)
        return NACK_BAD_IMAGE;
    if (get_u16(image + IMG_LENGTH) != IMAGE_SIZE || len != IMAGE_SIZE)
        return NACK_BAD_IMAGE;
    /* The CRC first: a damaged image is BAD_CRC even where its bytes would not parse. */
    uint32_t crc = 0xFFFFFFFFUL;
    for (uint16_t i = 0; i < IMG_CRC32; i++)
        crc = crc32_update(crc, image[i]);
    if ((crc ^ 0xFFFFFFFFUL) != get_u32(image + IMG_CRC32))
        return NACK_BAD_CRC;
    /* target_text: ASCII, NUL padding stripped from the end. */
    const uint8_t *text = image + IMG_TARGET_TEXT;
    uint8_t text_len = TARGET_TEXT_SIZE;
    while (text_len && text[text_len - 1] == 0)
        text_len--;
    for (uint8_t i = 0; i < text_len; i++)
        if (text[i] & 0x80)
            return NACK_BAD_IMAGE;
    if (image[IMG_BOOT_MODE] > MODE_WORK || !features_ok(get_u64(image + IMG_FEATURES)))
        return NACK_BAD_IMAGE;
    if (image[IMG_CONFLICT] > CONFLICT_RANDOM)
        return NACK_BAD_IMAGE;
    uint16_t table;
    if (!target_compile(text, text_len, &table))
        return NACK_BAD_IMAGE;
    uint16_t timeout = get_u16(image + IMG_TIMEOUT_MS);
    uint8_t period = image[IMG_CONTROL_PERIOD_MS];
    uint16_t telemetry = get_u16(image + IMG_TELEMETRY_PERIOD_MS);
    if (timeout < 50 || timeout > 60000 || period < 1 || period > 100 || telemetry > 60000)
        return NACK_BAD_IMAGE;
    for (uint8_t k = 0; k < 4; k++) {
        uint16_t on = get_u16(image + IMG_THRESHOLD_ON + 2 * k);
        uint16_t off = get_u16(image + IMG_THRESHOLD_OFF + 2 * k);
        if (on > ADC_MAX || off > ADC_MAX || off > on)
            return NACK_BAD_IMAGE;
    }
    for (uint8_t k = 0; k < 8; k++) {
        int16_t v = (int16_t)get_u16(image + IMG_PWM + 2 * k);
        if (v < -PWM_MAX || v > PWM_MAX)
            return NACK_BAD_IMAGE;
    }
    for (uint8_t k = 0; k < 4; k++) {
        uint16_t c = get_u16(image + IMG_CAPACITY + 2 * k);
        if (c < 1 || c > MAX_CAPACITY)
            return NACK_BAD_IMAGE;
    }
    if (table != get_u16(image + IMG_TARGET_TABLE))
        return NACK_BAD_IMAGE;
    if (cfg) {
        cfg->boot_mode = image[IMG_BOOT_MODE];
        cfg->conflict = image[IMG_CONFLICT];
        cfg->features = get_u64(image + IMG_FEATURES);
        cfg->target_table = table;
        cfg->seed = get_u32(image + IMG_SEED);
        cfg->timeout_ms = timeout;
        cfg->telemetry_period_ms = telemetry;
        for (uint8_t k = 0; k < 4; k++) {
            cfg->threshold_on[k] = get_u16(image + IMG_THRESHOLD_ON + 2 * k);
            cfg->threshold_off[k] = get_u16(image + IMG_THRESHOLD_OFF + 2 * k);
            cfg->pwm[k][0] = (int16_t)get_u16(image + IMG_PWM + 4 * k);
            cfg->pwm[k][1] = (int16_t)get_u16(image + IMG_PWM + 4 * k + 2);
            cfg->capacity[k] = get_u16(image + IMG_CAPACITY + 2 * k);
        }
    }
    return 0;
}

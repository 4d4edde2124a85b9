/* The board: boot, and the answer to every frame, handler for handler the model's
 * Board.  Nothing from the wire can crash it: a frame that does not fit its type
 * is answered by NACK with the code of DESIGN section 3. */
#include <avr/interrupt.h>
#include <avr/wdt.h>
#include <string.h>

#include "avr_config.h"
#include "board.h"
#include "cfgimage.h"
#include "flash.h"
#include "kb.h"
#include "learner.h"
#include "uart.h"

#ifndef DJSM_NATIVE
extern char __heap_start;  /* the linker's end of data + bss + noinit */
#endif

/* The active config: its image (CFG_READ, HELLO's config_crc) and its parsed fields. */
static uint8_t config_image[MM_CONFIG_COPY];
static config_t config;
static boot_config_t boot_config;
static saved_kb_t saved_kb;
static uint8_t flash_status;
static uint16_t table_full;

/* Config upload state between CFG_BEGIN and CFG_COMMIT. */
static struct {
    bool active;
    uint8_t slot;
    uint16_t size;
    uint16_t received;
    uint32_t crc;
} upload;

static uint64_t next_telemetry_ms;  /* t_ms + period may pass 2^32 */
static bool have_last_drive;
static uint32_t last_drive_t;
static decision_t last_drive;

/* Counters the model keeps across boot(), kept across a watchdog reset here. */
static uint16_t nacks __attribute__((section(".noinit")));

static uint16_t ram_used(void)
{
#ifdef DJSM_NATIVE
    /* Built for the host (native/native.c): no part's linker to ask; the model's figure. */
    uint16_t words = config.capacity[0] + config.capacity[1] + config.capacity[2] + config.capacity[3];
    return MM_RAM_USED_NO_TABLES + MM_WORD_BYTES * words;
#else
    return (uint16_t)((uint16_t)&__heap_start - RAMSTART) + AVR_STACK_RESERVE;
#endif
}

static uint16_t eeprom_used(void)
{
    /* The model's eeprom_used(): two config slots and two KB copies of these capacities. */
    uint16_t words = config.capacity[0] + config.capacity[1] + config.capacity[2] + config.capacity[3];
    return 2 * MM_SLOT_SIZE + 2 * (MM_KB_HEADER + MM_WORD_BYTES * words + MM_KB_TRAILER);
}

/* --- sending ---------------------------------------------------------------------- */

static void send_ack(const frame_t *f)
{
    uint8_t *p = tx_payload();
    p[0] = f->type;
    p[1] = f->seq;
    send_frame(MSG_ACK, 2);
}

static void send_nack(const frame_t *f, uint8_t code)
{
    uint8_t *p = tx_payload();
    nacks++;
    p[0] = f->type;
    p[1] = f->seq;
    p[2] = code;
    send_frame(MSG_NACK, 3);
}

static void send_hello(void)
{
    uint8_t *p = tx_payload();
    p[0] = PROTO_VERSION;
    put_u16(p + 1, FW_VERSION);
    /* config_crc names the config: the CRC-32 its image carries in its last 4 bytes. */
    memcpy(p + 3, config_image + IMG_CRC32, 4);
    put_u16(p + 7, ram_used());
    put_u16(p + 9, MM_RAM_TOTAL);
    put_u16(p + 11, eeprom_used());
    put_u16(p + 13, MM_EEPROM_TOTAL);
    p[15] = learner.mode;
    send_frame(MSG_HELLO, 16);
}

void emit_event(uint32_t t_ms, uint8_t kind, uint8_t sign, uint8_t rule, uint16_t word)
{
    uint8_t *p = tx_payload();
    put_u32(p, t_ms);
    p[4] = kind;
    p[5] = sign;
    p[6] = rule;
    put_u16(p + 7, word);
    send_frame(MSG_EVENT, 9);
}

void emit_home(uint32_t t_ms)
{
    uint8_t *p = tx_payload();
    put_u32(p, t_ms);
    p[4] = HOME_TIMEOUT;
    send_frame(MSG_HOME, 5);
}

void on_table_full(uint8_t table, uint16_t word)
{
    table_full++;
    emit_event(learner.t_ms, EV_TABLE_FULL, 0, table, word);
}

static void send_drive(uint32_t t_ms, decision_t d)
{
    uint8_t *p = tx_payload();
    int16_t left = 0, right = 0;
    if (d.action) {
        left = config.pwm[d.action - 1][0];
        right = config.pwm[d.action - 1][1];
    }
    put_u32(p, t_ms);
    p[4] = d.action;
    put_u16(p + 5, (uint16_t)left);
    put_u16(p + 7, (uint16_t)right);
    p[9] = d.source;
    send_frame(MSG_DRIVE, 10);
}

static void send_telemetry(uint32_t t_ms)
{
    uint8_t *p = tx_payload();
    put_u32(p, t_ms);
    p[4] = learner.mode;
    for (uint8_t t = 0; t < 4; t++)
        put_u16(p + 5 + 2 * t, kb_tables[t].count);
    put_u32(p + 13, learner.unknown_states);
    put_u16(p + 17, learner.homes);
    put_u16(p + 19, table_full);
    put_u16(p + 21, (uint16_t)(decoder_stats.too_short + decoder_stats.too_long + decoder_stats.bad_cobs +
                               decoder_stats.bad_crc));
    put_u32(p + 23, decoder_stats.dropped_bytes);
    put_u16(p + 27, uart_rx_overflow);
    put_u16(p + 29, uart_tx_overflow);
    put_u16(p + 31, nacks);
    p[33] = flash_status;
    put_u16(p + 34, ram_used());
    send_frame(MSG_TELEMETRY, 36);
}

static uint32_t last_t_or_zero(void)
{
    return have_last_drive ? last_drive_t : 0;
}

/* --- boot --------------------------------------------------------------------------- */

static void boot(uint8_t sim_flags)
{
    uint8_t status_in = (sim_flags & SIM_FLAG_FORMATTED) ? FS_FORMATTED : 0;
    flash_load_config(status_in, &boot_config, config_image, &config);
    if (boot_config.slot < 0 && (sim_flags & SIM_FLAG_FORMATTED)) {
        /* A fresh flash file: the factory config goes into slot A so it boots without a
         * host.  What was damaged in a file that had bytes is still reported. */
        uint8_t seen = (sim_flags & SIM_FLAG_HAD_BYTES) ? boot_config.status : FS_FORMATTED;
        flash_store_factory_config();
        flash_load_config(status_in, &boot_config, config_image, &config);
        boot_config.status |= seen;
    }
    kb_init(config.capacity, (config.features & FEAT_BAN) != 0, (config.features & FEAT_REVISE) != 0);
    flash_load_kb(&saved_kb);
    flash_status = boot_config.status | saved_kb.status;
    learner_init(&config);
    table_full = 0;
    upload.active = false;
    next_telemetry_ms = config.telemetry_period_ms;
    have_last_drive = false;
    decoder_reset();
    send_hello();
}

void board_start(bool warm, uint8_t sim_flags)
{
    if (!warm) {
        /* Power-on: what the model's Board.__init__ sets once. */
        nacks = 0;
        tx_seq = 0;
        memset(&decoder_stats, 0, sizeof decoder_stats);
        uart_rx_overflow = 0;
        uart_tx_overflow = 0;
    }
    boot(sim_flags);
}

/* --- handlers ----------------------------------------------------------------------- */

static void sent_drive(uint32_t t_ms, decision_t d)
{
    send_drive(t_ms, d);
    have_last_drive = true;
    last_drive_t = t_ms;
    last_drive = d;
    uint16_t period = config.telemetry_period_ms;
    if (period && t_ms >= next_telemetry_ms) {
        send_telemetry(t_ms);
        next_telemetry_ms = (uint64_t)t_ms + period;
    }
}

static bool read_adc(const uint8_t *p, uint16_t adc[4])
{
    for (uint8_t k = 0; k < 4; k++) {
        adc[k] = get_u16(p + 2 * k);
        if (adc[k] > ADC_MAX)
            return false;
    }
    return true;
}

static uint8_t inactive_slot(void)
{
    return boot_config.slot != 0 ? 0 : 1;
}

/* protocol.words.word_problem: a DJSM word a table may hold has one action bit, no
 * pair (sensor or memory) read as both 01 and 10, and a state that says something:
 * every sensor stated for an example, any sensor or memory bit for a hypothesis. */
static bool valid_word(uint16_t word, bool example)
{
    uint8_t c = word & WORD_C_MASK;
    if (c != 1 && c != 2 && c != 4 && c != 8)
        return false;
    uint8_t s = WORD_S(word);
    for (uint8_t k = 0; k < 4; k++) {
        uint8_t pair = (s >> (6 - 2 * k)) & 3;
        if (pair == 3 || (example && pair == 0))
            return false;
    }
    uint8_t memory = (uint8_t)(word >> 12);
    if ((memory & 3) == 3 || (memory >> 2) == 3)
        return false;
    return WORD_STATE(word) != 0;
}

static void on_cfg_commit(const frame_t *f)
{
    if (!upload.active || upload.received < upload.size) {
        send_nack(f, NACK_BAD_STATE);
        return;
    }
    upload.active = false;
    /* The image is read back from the slot: what is checked is what is stored.
     * The TX scratch holds it meanwhile (nothing is sent until the answer). */
    uint8_t *image = tx_payload() + 8;
    uint32_t crc = 0xFFFFFFFFUL;
    for (uint16_t i = 0; i < upload.size; i++) {
        image[i] = flash_read_slot_byte(upload.slot, i);
        crc = crc32_update(crc, image[i]);
    }
    if ((crc ^ 0xFFFFFFFFUL) != upload.crc) {
        send_nack(f, NACK_BAD_CRC);
        return;
    }
    uint8_t code = config_parse(image, upload.size, 0);
    if (code) {
        send_nack(f, code);
        return;
    }
    uint16_t capacity[4];
    image_capacity(image, capacity);
    if (!capacity_fits(capacity)) {
        send_nack(f, NACK_MEMORY_FULL);
        return;
    }
    flash_activate_slot(upload.slot, boot_config.generation + 1);
    send_ack(f);
    /* The ACK leaves before the reset, as on the model; then the watchdog reboots
     * the runtime, and boot sends HELLO with the new config's CRC. */
    uart_flush();
    cli();
    wdt_enable(COMMIT_RESET_WDTO);
    for (;;) {
    }
}

static void on_kb_write(const frame_t *f, uint8_t table)
{
    uint8_t n = (uint8_t)((f->len - 1) / 2);
    const uint8_t *p = f->payload + 1;
    bool example = table == TBL_POS_EXAMPLES || table == TBL_NEG_EXAMPLES;
    uint8_t sign = (table == TBL_POS_EXAMPLES || table == TBL_POS_HYPOTHESES) ? SIGN_POS : SIGN_NEG;
    /* All words are checked before any is stored, so a bad one changes nothing. */
    for (uint8_t i = 0; i < n; i++)
        if (!valid_word(get_u16(p + 2 * i), example)) {
            send_nack(f, NACK_OUT_OF_RANGE);
            return;
        }
    for (uint8_t i = 0; i < n; i++) {
        uint16_t w = get_u16(p + 2 * i);
        bool ok = example ? kb_add_example(sign, w).lost == 0 : kb_add_hypothesis(sign, w);
        if (!ok) {
            send_nack(f, NACK_MEMORY_FULL);
            return;
        }
    }
    send_ack(f);
}

void board_dispatch(const frame_t *f)
{
    const uint8_t *p = f->payload;
    uint8_t len = f->len;
    uint8_t type = f->type;
    /* Each type's payload size and field ranges first (protocol/messages.py: NACK 1
     * or 4 before any handler runs), then BUSY for changes while learning. */
    switch (type) {
    case MSG_PING: case MSG_HOMED:
        if (len != 4) goto bad_length;
        break;
    case MSG_HELLO_REQ: case MSG_CFG_COMMIT: case MSG_KB_CLEAR: case MSG_KB_SAVE: case MSG_STATUS_REQ:
        if (len != 0) goto bad_length;
        break;
    case MSG_SENSORS:
        if (len != 12) goto bad_length;
        break;
    case MSG_TEACH:
        if (len != 13) goto bad_length;
        if (p[12] > ACT_R) goto out_of_range;
        break;
    case MSG_SET_MODE:
        if (len != 1) goto bad_length;
        if (p[0] > MODE_WORK) goto out_of_range;
        break;
    case MSG_CFG_BEGIN:
        if (len != 6) goto bad_length;
        break;
    case MSG_CFG_DATA:
        if (len < 2 || len - 2 < 1 || len - 2 > MAX_CFG_CHUNK) goto bad_length;
        break;
    case MSG_CFG_READ:
        if (len != 3) goto bad_length;
        if (p[2] < 1 || p[2] > MAX_CFG_READ) goto out_of_range;
        break;
    case MSG_KB_READ:
        if (len != 4) goto bad_length;
        if (p[0] > TBL_NEG_HYPOTHESES || p[3] < 1 || p[3] > MAX_KB_ITEMS) goto out_of_range;
        break;
    case MSG_KB_WRITE:
        if (len < 1 || (len - 1) % 2) goto bad_length;
        if (p[0] > TBL_NEG_HYPOTHESES) goto out_of_range;
        if (len - 1 < 2 || (len - 1) / 2 > MAX_KB_ITEMS) goto bad_length;
        for (uint8_t i = 1; i < len; i += 2)
            if (get_u16(p + i) == 0) goto out_of_range;  /* words are 1..0xFFFF */
        break;
    default:
        send_nack(f, NACK_UNKNOWN_TYPE);
        return;
    }
    if ((type == MSG_SENSORS || type == MSG_TEACH)) {
        uint16_t adc[4];
        if (!read_adc(p + 4, adc)) goto out_of_range;
    }
    if ((type == MSG_CFG_BEGIN || type == MSG_KB_CLEAR || type == MSG_KB_WRITE || type == MSG_KB_SAVE) &&
        learner.mode != MODE_IDLE && learner.mode != MODE_WORK) {
        send_nack(f, NACK_BUSY);
        return;
    }

    switch (type) {
    case MSG_PING:
        memmove(tx_payload(), p, 4);
        send_frame(MSG_PONG, 4);
        return;
    case MSG_HELLO_REQ:
        send_hello();
        return;
    case MSG_SENSORS: case MSG_TEACH: {
        uint32_t t_ms = get_u32(p);
        uint16_t adc[4];
        read_adc(p + 4, adc);
        if (type == MSG_TEACH && learner.mode != MODE_LEARN_TEACHER) {
            send_nack(f, NACK_BAD_STATE);
            return;
        }
        if (have_last_drive && t_ms == last_drive_t) {
            send_drive(t_ms, last_drive);  /* a resent frame: the same tick, not a new one */
            return;
        }
        decision_t d = type == MSG_SENSORS ? learner_on_sensors(t_ms, adc)
                                           : learner_on_teach(t_ms, adc, p[12]);
        sent_drive(t_ms, d);
        return;
    }
    case MSG_HOMED:
        learner_homed();  /* idempotent, so a resent HOMED is harmless */
        send_ack(f);
        return;
    case MSG_SET_MODE:
        learner_set_mode(p[0], last_t_or_zero());
        have_last_drive = false;
        send_ack(f);
        return;
    case MSG_STATUS_REQ:
        send_telemetry(last_t_or_zero());
        return;
    case MSG_CFG_BEGIN: {
        uint16_t size = get_u16(p);
        if (size < 7 || size > MM_SLOT_IMAGE_MAX) {
            send_nack(f, NACK_OUT_OF_RANGE);
            return;
        }
        upload.slot = inactive_slot();
        flash_begin_slot(upload.slot);
        upload.active = true;
        upload.size = size;
        upload.crc = get_u32(p + 2);
        upload.received = 0;
        send_ack(f);
        return;
    }
    case MSG_CFG_DATA: {
        if (!upload.active) {
            send_nack(f, NACK_BAD_STATE);
            return;
        }
        uint16_t offset = get_u16(p);
        uint8_t n = len - 2;
        uint16_t end = offset + n;
        /* A chunk may repeat an earlier one (a retry) but may not leave a gap. */
        if (offset + (uint32_t)n > upload.size || offset > upload.received) {
            send_nack(f, NACK_OUT_OF_RANGE);
            return;
        }
        flash_write_slot_data(upload.slot, offset, p + 2, n);
        if (end > upload.received)
            upload.received = end;
        send_ack(f);
        return;
    }
    case MSG_CFG_COMMIT:
        on_cfg_commit(f);
        return;
    case MSG_CFG_READ: {
        uint16_t offset = get_u16(p);
        uint8_t n = p[2];
        if ((uint32_t)offset + n > IMAGE_SIZE) {
            send_nack(f, NACK_OUT_OF_RANGE);
            return;
        }
        uint8_t *out = tx_payload();
        put_u16(out, offset);
        memcpy(out + 2, config_image + offset, n);
        send_frame(MSG_CFG_BYTES, 2 + n);
        return;
    }
    case MSG_KB_READ: {
        const table_t *t = &kb_tables[p[0]];
        uint16_t index = get_u16(p + 1);
        if (index > t->count) {
            send_nack(f, NACK_OUT_OF_RANGE);
            return;
        }
        uint16_t n = t->count - index;
        if (n > p[3])
            n = p[3];
        uint8_t *out = tx_payload();
        uint8_t table = p[0];
        put_u16(out + 1, index);
        out[0] = table;
        put_u16(out + 3, t->count);
        for (uint16_t i = 0; i < n; i++)
            put_u16(out + 5 + 2 * i, t->w[index + i]);
        send_frame(MSG_KB_ITEMS, (uint8_t)(5 + 2 * n));
        return;
    }
    case MSG_KB_CLEAR:
        kb_clear();
        send_ack(f);
        return;
    case MSG_KB_WRITE:
        on_kb_write(f, p[0]);
        return;
    case MSG_KB_SAVE:
        if (!flash_save_kb(&saved_kb)) {
            send_nack(f, NACK_MEMORY_FULL);
            return;
        }
        send_ack(f);
        return;
    }
    return;
bad_length:
    send_nack(f, NACK_BAD_LENGTH);
    return;
out_of_range:
    send_nack(f, NACK_OUT_OF_RANGE);
}

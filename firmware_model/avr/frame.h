/* Framing of DESIGN section 3: COBS(type|seq|payload|crc16) 0x00, and the push decoder. */
#ifndef FRAME_H
#define FRAME_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    uint8_t type;
    uint8_t seq;
    uint8_t len;          /* payload bytes, 0..251 */
    const uint8_t *payload;
} frame_t;

/* The decoder's counters, as protocol.DecoderStats; they survive a watchdog reset
 * because the model's survive boot(). */
typedef struct {
    uint32_t dropped_bytes;
    uint16_t too_short, too_long, bad_cobs, bad_crc;
} decoder_stats_t;
extern decoder_stats_t decoder_stats;
extern uint8_t tx_seq;

uint16_t crc16_ccitt(const uint8_t *data, uint16_t n);
uint32_t crc32_update(uint32_t crc, uint8_t b);  /* zlib CRC-32: start at 0xFFFFFFFF, invert at the end */

void decoder_reset(void);  /* forget a partial frame, keep the counters */
/* One wire byte; true when it completed a good frame, which *out then describes
 * (its payload lives in the decoder's buffer until the next call). */
bool decoder_feed(uint8_t b, frame_t *out);

/* The payload of the next frame to send is built here, then send_frame() adds
 * type, seq and CRC and COBS-encodes it into the TX ring. */
uint8_t *tx_payload(void);
void send_frame(uint8_t type, uint8_t len);

/* Little-endian helpers for payloads and images. */
static inline uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | ((uint16_t)p[1] << 8)); }
static inline uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static inline uint64_t get_u64(const uint8_t *p) { return get_u32(p) | ((uint64_t)get_u32(p + 4) << 32); }
static inline void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}

#endif

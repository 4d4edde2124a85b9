/* COBS framing and CRCs.  The decoder mirrors protocol.FrameDecoder byte for byte:
 * the same causes of a drop, the same counts, resynchronising at the next 0x00. */
#include <avr/pgmspace.h>
#include <util/crc16.h>

#include "avr_config.h"
#include "frame.h"
#include "uart.h"

decoder_stats_t decoder_stats __attribute__((section(".noinit")));
uint8_t tx_seq __attribute__((section(".noinit")));

/* COBS is decoded in place: a decoding is never longer than its encoding. */
static uint8_t rx_buf[MM_FRAME_RX_BUFFER];
static uint16_t rx_len;
/* > 0 while discarding a frame too long for the buffer: the bytes it had so far. */
static uint32_t rx_overflow_bytes;

static uint8_t tx_scratch[MM_FRAME_TX_SCRATCH];

uint16_t crc16_ccitt(const uint8_t *data, uint16_t n)
{
    /* _crc_xmodem_update is poly 0x1021, MSB first: from init 0xFFFF it is CRC-16/IBM-3740. */
    uint16_t crc = 0xFFFF;
    while (n--)
        crc = _crc_xmodem_update(crc, *data++);
    return crc;
}

/* Half-byte table of the reflected zlib polynomial 0xEDB88320: 64 bytes of flash
 * instead of the usual 1 KB, about 60 cycles a byte. */
static const uint32_t crc32_nibble[16] PROGMEM = {
    0x00000000UL, 0x1DB71064UL, 0x3B6E20C8UL, 0x26D930ACUL, 0x76DC4190UL, 0x6B6B51F4UL,
    0x4DB26158UL, 0x5005713CUL, 0xEDB88320UL, 0xF00F9344UL, 0xD6D6A3E8UL, 0xCB61B38CUL,
    0x9B64C2B0UL, 0x86D3D2D4UL, 0xA00AE278UL, 0xBDBDF21CUL,
};

uint32_t crc32_update(uint32_t crc, uint8_t b)
{
    crc ^= b;
    crc = (crc >> 4) ^ pgm_read_dword(&crc32_nibble[crc & 0x0F]);
    crc = (crc >> 4) ^ pgm_read_dword(&crc32_nibble[crc & 0x0F]);
    return crc;
}

void decoder_reset(void)
{
    rx_len = 0;
    rx_overflow_bytes = 0;
}

static void drop(uint16_t *cause, uint32_t wire_bytes)
{
    (*cause)++;
    decoder_stats.dropped_bytes += wire_bytes + 1;  /* the delimiter goes with the frame */
}

static bool finish(frame_t *out)
{
    uint16_t n = rx_len;
    rx_len = 0;
    if (rx_overflow_bytes) {
        drop(&decoder_stats.too_long, rx_overflow_bytes);
        rx_overflow_bytes = 0;
        return false;
    }
    if (n == 0)
        return false;  /* a lone delimiter: an idle line or a sender's resync */
    /* COBS, in place: the write position never passes the read position. */
    uint16_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = rx_buf[i];  /* never 0: the 0x00 ended the frame */
        uint16_t end = i + code;
        if (end > n) {
            drop(&decoder_stats.bad_cobs, n);
            return false;
        }
        for (uint16_t k = i + 1; k < end; k++)
            rx_buf[o++] = rx_buf[k];
        i = end;
        if (code < 0xFF && i < n)
            rx_buf[o++] = 0;
    }
    if (o < MIN_BODY_SIZE) {
        drop(&decoder_stats.too_short, n);
        return false;
    }
    if (o > MAX_BODY_SIZE) {
        drop(&decoder_stats.too_long, n);
        return false;
    }
    if (crc16_ccitt(rx_buf, o - 2) != get_u16(&rx_buf[o - 2])) {
        drop(&decoder_stats.bad_crc, n);
        return false;
    }
    out->type = rx_buf[0];
    out->seq = rx_buf[1];
    out->len = (uint8_t)(o - MIN_BODY_SIZE);
    out->payload = &rx_buf[2];
    return true;
}

bool decoder_feed(uint8_t b, frame_t *out)
{
    if (b == 0)
        return finish(out);
    if (rx_overflow_bytes || rx_len >= MM_FRAME_RX_BUFFER) {
        /* Longer than any valid frame: keep nothing more, count it at the delimiter. */
        rx_overflow_bytes += rx_len + 1;
        rx_len = 0;
        return false;
    }
    rx_buf[rx_len++] = b;
    return false;
}

uint8_t *tx_payload(void)
{
    return &tx_scratch[2];
}

void send_frame(uint8_t type, uint8_t len)
{
    uint16_t n = (uint16_t)len + MIN_BODY_SIZE;
    tx_scratch[0] = type;
    tx_scratch[1] = tx_seq++;
    uint16_t crc = crc16_ccitt(tx_scratch, n - 2);
    put_u16(&tx_scratch[n - 2], crc);
    /* Worst case of COBS (one code byte per 254 and one more) plus the delimiter. */
    if (!uart_reserve(n + n / 254 + 2))
        return;
    /* Canonical COBS, as protocol.cobs.encode: a block of 254 non-zero bytes gets
     * code 0xFF, and no empty block follows one that ends the data. */
    uint16_t code_pos = 0, o = 1;
    uint8_t code = 1;
    for (uint16_t i = 0; i < n; i++) {
        uint8_t b = tx_scratch[i];
        if (b == 0) {
            uart_put_at(code_pos, code);
            code_pos = o++;
            code = 1;
            continue;
        }
        uart_put_at(o++, b);
        if (++code == 0xFF) {
            uart_put_at(code_pos, 0xFF);
            if (i + 1 == n) {
                code = 0;  /* the data ends with a full block: nothing more to close */
                break;
            }
            code_pos = o++;
            code = 1;
        }
    }
    if (code)
        uart_put_at(code_pos, code);
    uart_put_at(o++, 0x00);
    uart_publish(o);
}

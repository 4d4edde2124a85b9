/* The firmware's C sources built for the host machine, to run in the host's own
 * process (firmware_model/native.py loads it with ctypes).  The same board, learner,
 * knowledge base, flash layout and framing as the ATmega328P build, compiled from the
 * same files; what is the part's is replaced here:
 *   - the UART: bytes come in through djsm_feed() and replies go to a linear buffer
 *     the host drains after each call (no ring to overrun, as the model's);
 *   - the EEPROM: the flash file's 1024 bytes in memory; what a write sequence changed
 *     goes to the file in one pwrite when the firmware next starts to send, or the
 *     host's call ends, as the simavr host program saves the EEPROM when the part starts
 *     to send: a sequence lands whole, as each of the model's writes, and a process
 *     killed within one (the KB copy's header, words and CRC) leaves the file as it was;
 *   - the watchdog reset after CFG_COMMIT: unwinds to the host's call, which loads a
 *     fresh copy of this library (RAM as the part's reset leaves it) and hands it the
 *     .noinit counters (djsm_noinit_get/set);
 *   - ram_used: the model's memory-map figure (board.c, DJSM_NATIVE), as there is
 *     no linker figure of the part here.
 * One translation unit, so that the .noinit counters of every file are in reach. */
#include <errno.h>
#include <fcntl.h>
#include <setjmp.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../board.c"
#include "../cfgimage.c"
#include "../flash.c"
#include "../frame.c"
#include "../kb.c"
#include "../learner.c"

#define EEPROM_SIZE    MM_EEPROM_TOTAL
#define TX_BUFFER      32768
/* A call takes at most this many bytes, so that the replies to them fit TX_BUFFER
 * (each frame in is at least 3 bytes and its reply at most MAX_ENCODED_SIZE + 1). */
#define FEED_MAX       256

uint8_t native_gpior[3];
uint16_t uart_rx_overflow;
uint16_t uart_tx_overflow;

static uint8_t eeprom[EEPROM_SIZE];
static int flash_fd = -1;
static uint8_t tx_buffer[TX_BUFFER];
static uint32_t tx_len;
static jmp_buf reset_jump;
/* The bytes of eeprom[] written since the file was last written: [dirty_lo, dirty_hi). */
static uint16_t dirty_lo = EEPROM_SIZE, dirty_hi;

/* The write sequence so far to the flash file, in one pwrite. */
static void save_eeprom(void)
{
    if (dirty_hi > dirty_lo && flash_fd >= 0)
        (void)!pwrite(flash_fd, eeprom + dirty_lo, dirty_hi - dirty_lo, dirty_lo);
    dirty_lo = EEPROM_SIZE;
    dirty_hi = 0;
}

/* --- the UART ---------------------------------------------------------------------- */

void uart_init(void) {}
uint8_t uart_rx_count(void) { return 0; }
uint8_t uart_getc(void) { return 0; }

bool uart_reserve(uint16_t n)
{
    save_eeprom();  /* the firmware starts to send: what it wrote before is whole */
    if (n > MM_UART_TX_RING) {
        uart_tx_overflow++;
        return false;
    }
    return tx_len + n <= TX_BUFFER;
}

void uart_put_at(uint16_t i, uint8_t b) { tx_buffer[tx_len + i] = b; }
void uart_publish(uint16_t n) { tx_len += n; }
void uart_flush(void) { save_eeprom(); }

/* --- the EEPROM, saved to the flash file a write sequence at a time ------------------ */

static void write_eeprom(uint16_t at, const void *src, size_t n)
{
    if (at + n > EEPROM_SIZE)
        return;
    if (memcmp(eeprom + at, src, n) == 0)
        return;  /* an update writes only what changes */
    memcpy(eeprom + at, src, n);
    if (at < dirty_lo)
        dirty_lo = at;
    if (at + n > dirty_hi)
        dirty_hi = (uint16_t)(at + n);
}

static uint16_t at_of(const void *addr) { return (uint16_t)(uintptr_t)addr; }

uint8_t eeprom_read_byte(const uint8_t *addr) { return eeprom[at_of(addr) % EEPROM_SIZE]; }

uint16_t eeprom_read_word(const uint16_t *addr)
{
    uint16_t at = at_of(addr);
    return (uint16_t)(eeprom[at % EEPROM_SIZE] | eeprom[(at + 1) % EEPROM_SIZE] << 8);
}

uint32_t eeprom_read_dword(const uint32_t *addr)
{
    uint16_t at = at_of(addr);
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--)
        v = v << 8 | eeprom[(at + i) % EEPROM_SIZE];
    return v;
}

void eeprom_read_block(void *dst, const void *addr, size_t n)
{
    uint16_t at = at_of(addr);
    for (size_t i = 0; i < n; i++)
        ((uint8_t *)dst)[i] = eeprom[(at + i) % EEPROM_SIZE];
}

void eeprom_update_block(const void *src, void *addr, size_t n) { write_eeprom(at_of(addr), src, n); }

void eeprom_update_word(uint16_t *addr, uint16_t value)
{
    uint8_t b[2] = {(uint8_t)value, (uint8_t)(value >> 8)};
    write_eeprom(at_of(addr), b, 2);
}

void eeprom_update_dword(uint32_t *addr, uint32_t value)
{
    uint8_t b[4] = {(uint8_t)value, (uint8_t)(value >> 8), (uint8_t)(value >> 16), (uint8_t)(value >> 24)};
    write_eeprom(at_of(addr), b, 4);
}

/* --- the watchdog ------------------------------------------------------------------- */

void native_watchdog_reset(void)
{
    save_eeprom();
    longjmp(reset_jump, 1);
}

/* --- the host's calls ----------------------------------------------------------------- */

/* Open (or make) the flash file as the simavr host program does: what survives is kept,
 * what is missing reads as erased EEPROM, the file is made 1024 bytes.  Returns the
 * flags board_start() takes (SIM_FLAG_*), or -errno. */
int djsm_open(const char *path)
{
    int flags = 0;
    struct stat st;
    int exists = stat(path, &st) == 0;
    flash_fd = open(path, O_RDWR | O_CREAT, 0644);
    if (flash_fd < 0)
        return -errno;
    off_t size = exists ? st.st_size : 0;
    memset(eeprom, 0xFF, EEPROM_SIZE);
    if (pread(flash_fd, eeprom, EEPROM_SIZE, 0) < 0)
        return -errno;
    if (!exists || size != EEPROM_SIZE) {
        flags |= SIM_FLAG_FORMATTED;
        if (exists && size > 0)
            flags |= SIM_FLAG_HAD_BYTES;
        if (size > EEPROM_SIZE && ftruncate(flash_fd, EEPROM_SIZE) != 0)
            return -errno;
        if (size < EEPROM_SIZE &&
            pwrite(flash_fd, eeprom + size, EEPROM_SIZE - size, size) != (ssize_t)(EEPROM_SIZE - size))
            return -EIO;
    }
    return flags;
}

void djsm_close(void)
{
    save_eeprom();
    if (flash_fd >= 0)
        close(flash_fd);
    flash_fd = -1;
}

/* Power on (warm = 0) or start after the watchdog (warm = 1): HELLO goes to the TX buffer. */
void djsm_start(int warm, int flags)
{
    board_start(warm != 0, (uint8_t)flags);
    save_eeprom();
}

/* Feed up to FEED_MAX bytes from the line; the replies replace what the TX buffer held.
 * Returns the bytes of replies (djsm_tx() holds them), or, when a CFG_COMMIT reset the
 * part, -1 - that count: this copy must not be called again, djsm_taken() says how many
 * bytes it took, and the host starts a fresh copy with the rest. */
static int taken;

int djsm_feed(const uint8_t *data, int n)
{
    static frame_t frame;
    volatile int i = 0;
    tx_len = 0;
    if (n > FEED_MAX)
        n = FEED_MAX;
    if (setjmp(reset_jump)) {
        taken = i + 1;  /* the byte that completed the COMMIT was taken */
        return -1 - (int)tx_len;
    }
    for (; i < n; i++)
        if (decoder_feed(data[i], &frame))
            board_dispatch(&frame);
    save_eeprom();
    taken = n;
    return (int)tx_len;
}

int djsm_taken(void) { return taken; }
int djsm_feed_max(void) { return FEED_MAX; }

/* The replies of the last call (and HELLO after djsm_start), and taking them. */
const uint8_t *djsm_tx(void) { return tx_buffer; }
uint32_t djsm_tx_len(void) { return tx_len; }
void djsm_tx_clear(void) { tx_len = 0; }

/* What survives a watchdog reset (.noinit on the part), as opaque bytes. */
struct noinit {
    uint16_t nacks;
    uint8_t tx_seq;
    decoder_stats_t decoder_stats;
    uint16_t uart_rx_overflow;
    uint16_t uart_tx_overflow;
};

int djsm_noinit_size(void) { return (int)sizeof(struct noinit); }

void djsm_noinit_get(uint8_t *out)
{
    struct noinit s = {nacks, tx_seq, decoder_stats, uart_rx_overflow, uart_tx_overflow};
    memcpy(out, &s, sizeof s);
}

void djsm_noinit_set(const uint8_t *in)
{
    struct noinit s;
    memcpy(&s, in, sizeof s);
    nacks = s.nacks;
    tx_seq = s.tx_seq;
    decoder_stats = s.decoder_stats;
    uart_rx_overflow = s.uart_rx_overflow;
    uart_tx_overflow = s.uart_tx_overflow;
}

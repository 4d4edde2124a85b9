/* djsm-simavr: run the DJSM firmware ELF on a simulated ATmega328P (libsimavr) with
 * its UART0 on a serial device or a fresh pty, and its EEPROM in a flash file of the
 * model's format, so that it stands in for `python -m firmware_model` on the wire.
 *
 *   djsm-simavr [--port DEVICE] [--flash FILE] [--stats FILE] [--realtime] ELF
 *   djsm-simavr --replay FILE [--flash FILE] [--stats FILE] ELF
 *
 * Without --port a new pty is made; its device path is printed on stdout after the
 * marker line "djsm-simavr: uart0 on " (libsimavr prints on stdout too).
 *
 * Time: by default the simulation runs as fast as it can and a sleeping CPU waits
 * for the next byte from the line without simulated time passing, since the DJSM
 * runtime keeps time by the frames' t_ms, not by its own clock.  --realtime locks
 * simulated time to wall time while the CPU sleeps, as a real part would run.
 *
 * The flash file: loaded into the EEPROM at start (missing or of the wrong size it is
 * repaired as the model repairs it, and the firmware is told so); whatever the
 * firmware has written is saved to it before each byte the firmware sends and at
 * the end, so every write that was answered is in the file: a kill at any point
 * is a power cut.
 *
 * --stats FILE writes, at the end, JSON with the cycles of every control tick
 * (SENSORS/TEACH handled), the deepest stack and the static RAM.  --replay FILE
 * feeds a recorded host->firmware byte stream, one frame at a time once the
 * firmware is idle, discards what it sends, and stops at the end of the file
 * (`make firmware` measures the stack high-water mark this way).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>
#include <sim_time.h>
#include <avr_eeprom.h>
#include <avr_uart.h>

#define EEPROM_SIZE       1024
#define MARKER            "djsm-simavr: uart0 on "
/* Data-space addresses of the ATmega328P registers the firmware shares with us
 * (firmware_model/avr/avr_config.h names them). */
#define ADDR_GPIOR0       0x3E  /* flags for the firmware at power-on */
#define ADDR_GPIOR1       0x4A  /* frame trace: 0xFF at the start, the type at the end */
#define ADDR_GPIOR2       0x4B  /* written before the CPU sleeps with nothing to do */
#define ADDR_SPL          0x5D
#define ADDR_SPH          0x5E
#define RAMSTART          0x100
#define RAMEND            0x8FF
#define FLAG_FORMATTED    0x01
#define FLAG_HAD_BYTES    0x02
#define TRACE_START       0xFF
#define MSG_SENSORS       0x10
#define MSG_TEACH         0x11
/* Output kept for a host that does not read, beyond what the pty buffers. */
#define OUT_BUF           65536
#define IN_CHUNK          4096
/* How long an idle CPU waits on the line before looking at signals again. */
#define IDLE_POLL_MS      20
/* Instructions run between two looks at the line while the CPU is busy. */
#define RUN_BATCH         512

static volatile sig_atomic_t stop_requested;
static avr_t *avr;
static int port_fd = -1;
static int pty_slave = -1;  /* held open so the master never reads EIO */
static int flash_fd = -1;
static uint8_t *eeprom;               /* simavr's live EEPROM bytes */
static uint8_t eeprom_saved[EEPROM_SIZE];
static bool realtime;
static FILE *replay;
static bool replay_eof;

static avr_irq_t *uart_in;
static bool uart_xon;       /* the UART's input FIFO takes bytes */
static bool fifo_drained;   /* ... and has been emptied since the last push */
static bool pace_wait;      /* replay: a frame was pushed, wait until it is handled */
static uint8_t in_buf[IN_CHUNK];
static size_t in_len, in_pos;
static uint8_t out_buf[OUT_BUF];
static size_t out_len;
static unsigned long out_dropped;
static bool port_closed;

static uint16_t min_sp = RAMEND;
static uint32_t static_ram;  /* data + bss + noinit, from the ELF's __heap_start */
static avr_cycle_count_t frame_start;
static bool frame_open;
static avr_cycle_count_t frame_slept;  /* cycles the CPU slept in the open frame */
static uint32_t *tick_cycles, *tick_busy;
static size_t ticks, ticks_cap;
static uint32_t frame_max[256];
static unsigned long frames;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static void die(const char *what)
{
    fprintf(stderr, "djsm-simavr: %s\n", what);
    exit(2);
}

/* --- flash file ------------------------------------------------------------------ */

static void mkdir_parents(const char *path)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1; *p; p++)
        if (*p == '/') {
            *p = 0;
            mkdir(buf, 0755);
            *p = '/';
        }
}

/* As the model's Flash(): keep whatever bytes survive, what is missing reads as
 * erased EEPROM, and the file is made 1024 bytes at once. */
static uint8_t open_flash(const char *path, uint8_t *image)
{
    uint8_t flags = 0;
    struct stat st;
    bool exists = stat(path, &st) == 0;
    mkdir_parents(path);
    flash_fd = open(path, O_RDWR | O_CREAT, 0644);
    if (flash_fd < 0) {
        fprintf(stderr, "djsm-simavr: cannot open flash file %s: %s\n", path, strerror(errno));
        exit(2);
    }
    off_t size = exists ? st.st_size : 0;
    memset(image, 0xFF, EEPROM_SIZE);
    ssize_t got = pread(flash_fd, image, EEPROM_SIZE, 0);
    if (got < 0)
        die("cannot read the flash file");
    if (!exists || size != EEPROM_SIZE) {
        flags |= FLAG_FORMATTED;
        if (exists && size > 0)
            flags |= FLAG_HAD_BYTES;
        if (size > EEPROM_SIZE && ftruncate(flash_fd, EEPROM_SIZE) != 0)
            die("cannot cut the flash file to size");
        if (size < EEPROM_SIZE &&
            pwrite(flash_fd, image + size, EEPROM_SIZE - size, size) != (ssize_t)(EEPROM_SIZE - size))
            die("cannot write the flash file");
    }
    return flags;
}

/* Write what changed since the last save, as one pwrite(): a kill cannot land in
 * the middle of what the firmware wrote between two of its answers. */
static void save_eeprom(void)
{
    int lo = -1, hi = -1;
    for (int i = 0; i < EEPROM_SIZE; i++)
        if (eeprom[i] != eeprom_saved[i]) {
            if (lo < 0)
                lo = i;
            hi = i;
        }
    if (lo < 0)
        return;
    if (pwrite(flash_fd, eeprom + lo, hi - lo + 1, lo) != hi - lo + 1) {
        fprintf(stderr, "djsm-simavr: flash write failed: %s\n", strerror(errno));
        return;
    }
    memcpy(eeprom_saved + lo, eeprom + lo, hi - lo + 1);
}

/* --- the line ---------------------------------------------------------------------- */

static void set_raw(int fd)
{
    struct termios t;
    if (tcgetattr(fd, &t) != 0)
        return;  /* not a tty: a plain file or socket is used as it is */
    cfmakeraw(&t);
    cfsetispeed(&t, B115200);
    cfsetospeed(&t, B115200);
    t.c_cflag |= CLOCAL | CREAD;
    tcsetattr(fd, TCSANOW, &t);  /* TCSANOW: nothing the host already wrote is flushed */
}

static void open_port(const char *device)
{
    if (device) {
        port_fd = open(device, O_RDWR | O_NOCTTY | O_NONBLOCK);
        if (port_fd < 0) {
            fprintf(stderr, "djsm-simavr: cannot open port %s: %s\n", device, strerror(errno));
            exit(2);
        }
        set_raw(port_fd);
        return;
    }
    port_fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (port_fd < 0 || grantpt(port_fd) != 0 || unlockpt(port_fd) != 0)
        die("cannot make a pty");
    const char *name = ptsname(port_fd);
    if (!name)
        die("cannot name the pty");
    pty_slave = open(name, O_RDWR | O_NOCTTY);
    if (pty_slave < 0)
        die("cannot open the pty's slave side");
    set_raw(pty_slave);
    fcntl(port_fd, F_SETFL, fcntl(port_fd, F_GETFL) | O_NONBLOCK);
    printf("%s%s\n", MARKER, name);
    fflush(stdout);
}

static void flush_output(void)
{
    if (replay) {
        out_len = 0;  /* a replay discards what the firmware says */
        return;
    }
    while (out_len) {
        ssize_t n = write(port_fd, out_buf, out_len);
        if (n <= 0)
            return;  /* the line is full: the rest waits */
        memmove(out_buf, out_buf + n, out_len - n);
        out_len -= n;
    }
}

static void on_uart_output(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    /* The firmware starts to answer: everything it wrote before is in the file first. */
    save_eeprom();
    if (out_len == OUT_BUF) {
        out_dropped++;
        return;
    }
    out_buf[out_len++] = (uint8_t)value;
    if (out_len >= 64)
        flush_output();
}

static void on_uart_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (value) {
        uart_xon = true;
        fifo_drained = true;
    }
}

static void on_uart_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (value)
        uart_xon = false;
}

static void read_line_input(void)
{
    if (in_pos < in_len || port_closed)
        return;
    in_pos = in_len = 0;
    if (replay) {
        if (!pace_wait && !replay_eof) {
            /* One frame: up to and including its 0x00. */
            int c;
            while (in_len < sizeof in_buf && (c = fgetc(replay)) != EOF) {
                in_buf[in_len++] = (uint8_t)c;
                if (c == 0)
                    break;
            }
            if (c == EOF)
                replay_eof = true;
        }
        return;
    }
    ssize_t n = read(port_fd, in_buf, sizeof in_buf);
    if (n > 0) {
        in_len = (size_t)n;
    } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        port_closed = true;  /* the other end went away: a board without a host stops */
    }
}

static void push_input(void)
{
    while (in_pos < in_len && uart_xon) {
        uint8_t b = in_buf[in_pos++];
        fifo_drained = false;
        avr_raise_irq(uart_in, b);
        if (replay && b == 0)
            pace_wait = true;
    }
}

static void service_line(void)
{
    flush_output();
    read_line_input();
    push_input();
}

/* --- firmware hooks ---------------------------------------------------------------- */

static void on_trace(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    a->data[addr] = v;
    if (v == TRACE_START) {
        frame_start = a->cycle;
        frame_slept = 0;
        frame_open = true;
        return;
    }
    if (!frame_open || a->cycle < frame_start)
        return;  /* a reset came in between */
    frame_open = false;
    uint32_t cycles = (uint32_t)(a->cycle - frame_start);
    frames++;
    if (cycles > frame_max[v])
        frame_max[v] = cycles;
    if (v == MSG_SENSORS || v == MSG_TEACH) {
        if (ticks == ticks_cap) {
            ticks_cap = ticks_cap ? 2 * ticks_cap : 4096;
            tick_cycles = realloc(tick_cycles, ticks_cap * sizeof *tick_cycles);
            tick_busy = realloc(tick_busy, ticks_cap * sizeof *tick_busy);
            if (!tick_cycles || !tick_busy)
                die("out of memory");
        }
        /* Busy: the cycles the CPU ran, not those it slept waiting for room in the TX ring. */
        tick_busy[ticks] = cycles - (uint32_t)(frame_slept < cycles ? frame_slept : cycles);
        tick_cycles[ticks++] = cycles;
    }
}

static void on_idle(struct avr_t *a, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)param;
    a->data[addr] = v;
    if (replay && pace_wait && fifo_drained && in_pos >= in_len)
        pace_wait = false;  /* the frame was read and handled: the next one may come */
}

static uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec;
}

static uint64_t wall_start_ns;
static avr_cycle_count_t sim_base;  /* cycles before the last reset (the counter restarts) */

/* Replaces simavr's sleep (a usleep to keep wall time): wake as soon as the line
 * has a byte, and wait on the line only when nothing in the part is pending. */
static void on_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    if (frame_open)
        frame_slept += how_long + 1;  /* the core adds 1 + how_long after this call */
    service_line();
    if (stop_requested || port_closed || (replay && replay_eof && in_pos >= in_len))
        return;
    if (in_pos < in_len)
        return;  /* bytes wait for the FIFO to drain */
    int timeout_ms = -1;
    if (realtime) {
        uint64_t due = avr_cycles_to_nsec(a, sim_base + a->cycle + how_long);
        uint64_t elapsed = now_ns() - wall_start_ns;
        if (elapsed >= due)
            return;
        timeout_ms = (int)((due - elapsed) / 1000000ULL);
        if (timeout_ms == 0)
            return;
    } else if (a->cycle_timers.timer != NULL || replay) {
        return;  /* a timer is due: jump to it at once */
    }
    if (timeout_ms < 0 || timeout_ms > IDLE_POLL_MS)
        timeout_ms = IDLE_POLL_MS;
    struct pollfd pfd = {port_fd, POLLIN, 0};
    if (poll(&pfd, 1, timeout_ms) > 0)
        service_line();
}

static uint32_t symbol_address(elf_firmware_t *fw, const char *name)
{
    for (uint32_t i = 0; i < fw->symbolcount; i++)
        if (fw->symbol[i] && strcmp(fw->symbol[i]->symbol, name) == 0)
            return fw->symbol[i]->addr;
    return 0;
}

static void quiet_logger(avr_t *a, const int level, const char *format, va_list ap)
{
    (void)a;
    if (level <= LOG_ERROR)
        vfprintf(stderr, format, ap);
}

static int compare_u32(const void *x, const void *y)
{
    uint32_t a = *(const uint32_t *)x, b = *(const uint32_t *)y;
    return a < b ? -1 : a > b;
}

/* The same percentile rule as host/lab/bench.py: the value at index int(q * n) of the sorted list. */
static void percentiles(FILE *f, const char *name, uint32_t *v)
{
    uint32_t p50 = 0, p99 = 0, max = 0;
    if (ticks) {
        qsort(v, ticks, sizeof *v, compare_u32);
        p50 = v[(size_t)(0.50 * ticks) < ticks ? (size_t)(0.50 * ticks) : ticks - 1];
        p99 = v[(size_t)(0.99 * ticks) < ticks ? (size_t)(0.99 * ticks) : ticks - 1];
        max = v[ticks - 1];
    }
    fprintf(f, "\"%s_p50\": %u, \"%s_p99\": %u, \"%s_max\": %u, ", name, p50, name, p99, name, max);
}

static void write_stats(const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "djsm-simavr: cannot write %s: %s\n", path, strerror(errno));
        return;
    }
    unsigned stack = RAMEND - min_sp;
    fprintf(f, "{\"f_cpu\": %u, \"ticks\": %zu, ", avr->frequency, ticks);
    percentiles(f, "tick_cycles", tick_cycles);
    percentiles(f, "tick_busy_cycles", tick_busy);
    fprintf(f, "\"frames\": %lu, \"static_ram\": %u, \"stack_high_water\": %u, "
               "\"ram_peak\": %u, \"output_dropped\": %lu, \"frame_cycles_max\": {",
            frames, static_ram, stack, static_ram + stack, out_dropped);
    bool first = true;
    for (int t = 0; t < 256; t++)
        if (frame_max[t]) {
            fprintf(f, "%s\"0x%02X\": %u", first ? "" : ", ", t, frame_max[t]);
            first = false;
        }
    fprintf(f, "}}\n");
    fclose(f);
}

static void usage(void)
{
    fprintf(stderr, "usage: djsm-simavr [--port DEVICE | --replay FILE] [--flash FILE] [--stats FILE] "
                    "[--realtime] FIRMWARE.elf\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *device = NULL, *flash_path = "robot.flash", *stats = NULL, *elf = NULL, *replay_path = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--port") && i + 1 < argc)
            device = argv[++i];
        else if (!strcmp(argv[i], "--flash") && i + 1 < argc)
            flash_path = argv[++i];
        else if (!strcmp(argv[i], "--stats") && i + 1 < argc)
            stats = argv[++i];
        else if (!strcmp(argv[i], "--replay") && i + 1 < argc)
            replay_path = argv[++i];
        else if (!strcmp(argv[i], "--realtime"))
            realtime = true;
        else if (argv[i][0] == '-' || elf)
            usage();
        else
            elf = argv[i];
    }
    if (!elf)
        usage();

    /* A firmware whose host died must not linger: it dies with its parent.  A parent
     * that died before the prctl() left us to init already. */
    pid_t parent = getppid();
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent || parent == 1)
        return 0;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    uint8_t image[EEPROM_SIZE];
    uint8_t flags = open_flash(flash_path, image);
    if (replay_path) {
        replay = fopen(replay_path, "rb");
        if (!replay)
            die("cannot open the replay file");
    } else {
        open_port(device);
    }

    /* libsimavr prints on stdout while it loads: keep that off our stdout. */
    fflush(stdout);
    int saved_stdout = dup(1), devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    avr_global_logger_set(quiet_logger);
    static elf_firmware_t fw;
    if (elf_read_firmware(elf, &fw) != 0 || !fw.mmcu[0]) {
        dup2(saved_stdout, 1);
        fprintf(stderr, "djsm-simavr: cannot load firmware %s (no ELF with an .mmcu section)\n", elf);
        return 2;
    }
    avr = avr_make_mcu_by_name(fw.mmcu);
    if (!avr) {
        dup2(saved_stdout, 1);
        die("the ELF names an unknown part");
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);
    fflush(stdout);
    dup2(saved_stdout, 1);
    close(saved_stdout);
    close(devnull);
    uint32_t heap = symbol_address(&fw, "__heap_start");
    static_ram = heap ? (heap & 0xFFFF) - RAMSTART : 0;

    avr_eeprom_desc_t ee = {.ee = NULL, .offset = 0, .size = 0};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_GET, &ee);  /* returns -1 even when it worked */
    if (!ee.ee)
        die("no EEPROM in this part");
    eeprom = ee.ee;
    memcpy(eeprom, image, EEPROM_SIZE);
    memcpy(eeprom_saved, image, EEPROM_SIZE);

    uint32_t uart_flags = 0;  /* no console echo, no sleep on status polls */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &uart_flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_output, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_uart_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_uart_xoff, NULL);
    avr_register_io_write(avr, ADDR_GPIOR1, on_trace, NULL);
    avr_register_io_write(avr, ADDR_GPIOR2, on_idle, NULL);
    avr->sleep = on_sleep;
    avr->data[ADDR_GPIOR0] = flags;  /* read by the firmware's first lines of main() */

    wall_start_ns = now_ns();
    int state = cpu_Running;
    avr_cycle_count_t last_cycle = 0;
    while (!stop_requested && !port_closed) {
        for (int i = 0; i < RUN_BATCH; i++) {
            state = avr_run(avr);
            uint16_t sp = (uint16_t)(avr->data[ADDR_SPL] | (avr->data[ADDR_SPH] << 8));
            if (sp < min_sp)
                min_sp = sp;
            if (avr->cycle < last_cycle)
                sim_base += last_cycle;  /* a watchdog reset restarted the counter */
            last_cycle = avr->cycle;
        }
        if (state == cpu_Done || state == cpu_Crashed)
            break;
        service_line();
        if (replay && replay_eof && in_pos >= in_len && !pace_wait)
            break;
    }
    save_eeprom();
    flush_output();
    if (stats)
        write_stats(stats);
    if (state == cpu_Done || state == cpu_Crashed) {
        fprintf(stderr, "djsm-simavr: the firmware stopped (%s) at pc 0x%04X\n",
                state == cpu_Done ? "sleep with interrupts off" : "crashed", (unsigned)avr->pc);
        return 1;
    }
    return 0;
}

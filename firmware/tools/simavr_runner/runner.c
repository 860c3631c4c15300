/*
 * smartcup simavr runner: runs the Arduino firmware (ATmega328P, 16 MHz) in
 * simavr with the cup board's I2C chips emulated on the TWI bus.
 *
 *   simavr_runner [--port N | --pty] [--freq HZ] [--fast] [--chambers P1,...,PN]
 *                 [--func NAME=ADDR]... FIRMWARE.elf|.hex
 *
 * --chambers: the cup, the mux port of chamber 1..N (3..8 distinct ports 0..7; the image's
 * channel map): one emulated MPRLS per chamber, behind a PCA9546A when N <= 4 and every
 * port is below 4, else a PCA9548A. Default: 4 chambers on ports 0..3.
 *
 * UART0 <-> one TCP client on 127.0.0.1:PORT (TCP_NODELAY; pyserial URL
 * socket://127.0.0.1:PORT). The CPU starts when the first client connects; later
 * clients may disconnect and reconnect (bytes sent while none is connected are
 * dropped, like an unplugged cable). --pty: a pseudo-terminal instead (raw mode;
 * the first line names it, e.g. "ready uart=/dev/pts/3"); the CPU starts when
 * the slave is first opened, output is dropped while no one has it open.
 * Host->device bytes enter simavr's UART only while it signals XON, and simavr
 * delivers them at the baud rate, so the firmware sees the timing of a real
 * 115200 baud line.
 *
 * Control channel: stdin/stdout, one line per command, one line per answer.
 * The first stdout line is "ready uart=socket://127.0.0.1:PORT". simavr's own
 * log goes to stderr. Commands:
 *   p CH CPA          set chamber CH (0..3) pressure, centipascal  -> "ok"
 *   f TARGET KIND     fault, numbered as SET_FAULT in docs/protocol.md: TARGET
 *                     0..3 sensor, 4 mux, 255 all (KIND 0 only); KIND 0 none,
 *                     1 NACK, 2 busy forever, 3 integrity error, 4 saturation,
 *                     5 not powered, 6 bus error (mux: 0, 1, 6)     -> "ok"
 *   s                 state: JSON line (cycle, pressures, faults, bus counters)
 *   c                 cycle statistics of marked regions: JSON line
 *   z                 reset the statistics                          -> "ok"
 *   q                 quit
 * A bad command answers "err <reason>". EOF on stdin ends the runner.
 *
 * Firmware side channel (general purpose I/O registers, unused by the Arduino
 * core): GPIOR1 shifts in data bytes (MSB first), a write to GPIOR0 runs a
 * command and leaves its result in GPIOR0: 0x01 probe -> 0xA5; 0x10|ch set
 * pressure (data = uint32 cPa) -> 0x00; 0x20 set fault (data = target << 8 |
 * kind) -> 0x00; bad argument -> 0xEE. On a real ATmega328P GPIOR0 reads back the
 * value written, which is how the firmware tells the Uno from emu-avr.
 * GPIOR2: region markers for cycle counting: 0x80|id begins region id
 * (0..15), id ends it.
 *
 * Cycle counting: exact simavr cycles. Per region: count, and min/max/total of
 * the inclusive cycles, of the cycles minus those the CPU slept, and of the
 * cycles minus sleep and interrupt handlers. --func NAME=ADDR (byte address of
 * a function, e.g. from the ELF symbol table) times every call of that
 * function from its first instruction to the instruction after its RET.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_twi.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_hex.h>

#include "sim/sim_chips.h"

#define GPIOR0_ADDR 0x3E
#define GPIOR1_ADDR 0x4A
#define GPIOR2_ADDR 0x4B
#define VECTORS_END (26u * 4u) /* ATmega328P: 26 vectors of 4 bytes */
#define MAX_REGIONS 24
#define MAX_MARKS 16
#define MAX_ISR_DEPTH 8

typedef struct {
    char name[32];
    uint32_t addr;      /* function byte address (funcs only) */
    int active;
    uint16_t entry_sp;
    uint32_t ret_pc;
    uint64_t t0, sleep0, isr0;
    uint64_t count;
    uint64_t incl_min, incl_max, incl_total;
    uint64_t cpu_min, cpu_max, cpu_total;
    uint64_t pure_min, pure_max, pure_total;
} region_t;

static avr_t *avr;
static sim_chips_t chips;
static int fast_mode;

static region_t regions[MAX_REGIONS];
static int n_funcs;                    /* regions[0..n_funcs-1]: functions */
static region_t *marks[MAX_MARKS];     /* marker regions, created on first use */
static int n_regions;

static uint64_t sleep_cycles; /* total cycles the CPU slept */
static uint64_t isr_cycles;   /* total cycles spent in interrupt handlers */
static struct { uint16_t sp; uint32_t ret; uint64_t t0; } isr_stack[MAX_ISR_DEPTH];
static int isr_depth;

static uint32_t shift_reg;

/* ---- UART bridge --------------------------------------------------------- */
static int listen_fd = -1, client_fd = -1;
static int pty_fd = -1; /* --pty: the master side; client_fd = pty_fd while the slave is open */
static avr_irq_t *uart_in_irq;
static int uart_xoff;
static uint8_t rx_buf[4096];
static size_t rx_len, rx_pos;
static uint8_t tx_buf[1 << 16];
static size_t tx_len;
static uint64_t tx_dropped;
static uint64_t rx_busy_until; /* cycle until which simavr's UART has RX bytes */
static uint64_t tx_busy_until; /* cycle until which the UART is still sending */
static uint64_t last_rx_cycle, last_tx_cycle; /* last byte from / to the host */
static uint8_t last_rx_byte = 0xFF;
#define HOST_WAIT_S 1u
static unsigned reply_budget; /* bytes of an answer still to be sent at full speed */
#define REPLY_BYTES 320u      /* more than the largest frame (246 bytes encoded) */
#define UART_BAUD 115200u

/* ---- control channel ----------------------------------------------------- */
static char ctl_line[512];
static size_t ctl_len;
static int quit_requested;

static uint16_t sp_now(void)
{
    return (uint16_t)(avr->data[R_SPL] | (avr->data[R_SPH] << 8));
}

static void logger(avr_t *a, const int level, const char *fmt, va_list ap)
{
    (void)a;
    if (level <= LOG_WARNING)
        vfprintf(stderr, fmt, ap);
}

static void say(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    fputc('\n', stdout);
    fflush(stdout);
}

/* ---- regions --------------------------------------------------------------- */
static region_t *new_region(const char *name)
{
    region_t *r;
    if (n_regions >= MAX_REGIONS)
        return NULL;
    r = &regions[n_regions++];
    memset(r, 0, sizeof(*r));
    snprintf(r->name, sizeof(r->name), "%s", name);
    r->incl_min = r->cpu_min = r->pure_min = UINT64_MAX;
    return r;
}

static void region_begin(region_t *r)
{
    r->active = 1;
    r->t0 = avr->cycle;
    r->sleep0 = sleep_cycles;
    r->isr0 = isr_cycles;
}

static void acc(uint64_t v, uint64_t *mn, uint64_t *mx, uint64_t *tot)
{
    if (v < *mn)
        *mn = v;
    if (v > *mx)
        *mx = v;
    *tot += v;
}

static void region_end(region_t *r)
{
    uint64_t incl = avr->cycle - r->t0;
    uint64_t slept = sleep_cycles - r->sleep0;
    uint64_t isr = isr_cycles - r->isr0;
    /* an open interrupt handler has not been added to isr_cycles yet */
    r->active = 0;
    r->count++;
    acc(incl, &r->incl_min, &r->incl_max, &r->incl_total);
    acc(incl - slept, &r->cpu_min, &r->cpu_max, &r->cpu_total);
    acc(incl - slept - (isr > incl - slept ? incl - slept : isr), &r->pure_min, &r->pure_max,
        &r->pure_total);
}

static void stats_reset(void)
{
    int i;
    for (i = 0; i < n_regions; i++) {
        region_t *r = &regions[i];
        r->count = 0;
        r->incl_total = r->cpu_total = r->pure_total = 0;
        r->incl_max = r->cpu_max = r->pure_max = 0;
        r->incl_min = r->cpu_min = r->pure_min = UINT64_MAX;
    }
}

static void print_stats(void)
{
    char out[8192];
    size_t n = 0;
    int i;
    n += (size_t)snprintf(out + n, sizeof(out) - n,
                          "{\"cycle\": %llu, \"freq\": %u, \"sleep_cycles\": %llu, "
                          "\"isr_cycles\": %llu, \"regions\": {",
                          (unsigned long long)avr->cycle, avr->frequency,
                          (unsigned long long)sleep_cycles, (unsigned long long)isr_cycles);
    for (i = 0; i < n_regions && n < sizeof(out) - 512; i++) {
        region_t *r = &regions[i];
        uint64_t z = r->count ? 0 : 1; /* print 0 for min of an empty region */
        n += (size_t)snprintf(
            out + n, sizeof(out) - n,
            "%s\"%s\": {\"count\": %llu, \"incl_min\": %llu, \"incl_max\": %llu, "
            "\"incl_total\": %llu, \"cpu_min\": %llu, \"cpu_max\": %llu, \"cpu_total\": %llu, "
            "\"pure_min\": %llu, \"pure_max\": %llu, \"pure_total\": %llu}",
            i ? ", " : "", r->name, (unsigned long long)r->count,
            (unsigned long long)(z ? 0 : r->incl_min), (unsigned long long)r->incl_max,
            (unsigned long long)r->incl_total, (unsigned long long)(z ? 0 : r->cpu_min),
            (unsigned long long)r->cpu_max, (unsigned long long)r->cpu_total,
            (unsigned long long)(z ? 0 : r->pure_min), (unsigned long long)r->pure_max,
            (unsigned long long)r->pure_total);
    }
    snprintf(out + n, sizeof(out) - n, "}}");
    say("%s", out);
}

/* Called after every instruction: interrupt entry/exit and function calls. */
static void track(uint32_t prev_pc)
{
    uint32_t pc = avr->pc;
    int i;
    if (pc < VECTORS_END && prev_pc >= VECTORS_END && isr_depth < MAX_ISR_DEPTH) {
        /* an interrupt was taken: the return address is on the stack */
        uint16_t sp = sp_now();
        uint32_t ret = ((uint32_t)avr->data[sp + 1] << 8 | avr->data[sp + 2]) * 2u;
        isr_stack[isr_depth].sp = sp;
        isr_stack[isr_depth].ret = ret;
        isr_stack[isr_depth].t0 = avr->cycle;
        isr_depth++;
    } else if (isr_depth > 0 && pc == isr_stack[isr_depth - 1].ret &&
               sp_now() == (uint16_t)(isr_stack[isr_depth - 1].sp + 2)) {
        isr_depth--;
        isr_cycles += avr->cycle - isr_stack[isr_depth].t0;
    }
    for (i = 0; i < n_funcs; i++) {
        region_t *r = &regions[i];
        if (!r->active) {
            if (pc == r->addr) {
                uint16_t sp = sp_now();
                r->entry_sp = sp;
                r->ret_pc = ((uint32_t)avr->data[sp + 1] << 8 | avr->data[sp + 2]) * 2u;
                region_begin(r);
            }
        } else if (pc == r->ret_pc && sp_now() == (uint16_t)(r->entry_sp + 2)) {
            region_end(r);
        }
    }
}

/* ---- firmware side channel ------------------------------------------------- */
static void gpior1_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *p)
{
    (void)p;
    a->data[addr] = v;
    shift_reg = (shift_reg << 8) | v;
}

static void gpior0_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *p)
{
    uint8_t res = 0xEE;
    (void)p;
    if (v == 0x01) {
        res = 0xA5;
    } else if ((v & 0xF0) == 0x10) {
        res = sim_chips_set_pressure(&chips, v & 0x0Fu, shift_reg) == 0 ? 0x00 : 0xEE;
    } else if (v == 0x20) {
        res = sim_chips_set_fault(&chips, (uint8_t)(shift_reg >> 8), (uint8_t)shift_reg) == 0
                  ? 0x00
                  : 0xEE;
    }
    a->data[addr] = res;
}

static void gpior2_write(avr_t *a, avr_io_addr_t addr, uint8_t v, void *p)
{
    unsigned id = v & 0x7Fu;
    (void)p;
    a->data[addr] = v;
    if (id >= MAX_MARKS)
        return;
    if (!marks[id]) {
        char name[16];
        snprintf(name, sizeof(name), "mark%u", id);
        marks[id] = new_region(name);
        if (!marks[id])
            return;
    }
    if (v & 0x80)
        region_begin(marks[id]);
    else if (marks[id]->active)
        region_end(marks[id]);
}

/* ---- TWI ------------------------------------------------------------------- */
#define TWSR_ADDR 0xB9
#define TW_NO_INFO 0xF8
static avr_irq_t *twi_in_irq;
static region_t *conv_period;

/* A device with the BUS_ERROR fault is addressed: every TWI state the master
 * reaches in this transaction reads as 0x00 (bus error), as when SDA/SCL
 * misbehave. The prescaler bits of TWSR are kept. */
static void twi_status(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (chips.bus_error && value != TW_NO_INFO)
        avr->data[TWSR_ADDR] &= 0x03u;
}

static void twi_out(avr_irq_t *irq, uint32_t value, void *param)
{
    avr_twi_msg_irq_t m;
    (void)irq;
    (void)param;
    m.u.v = value;
    if (m.u.twi.msg & TWI_COND_STOP) {
        /* region "conv_period": from one conversion start of chamber 0 to the
         * next, i.e. one full sensor-read-and-predict loop */
        if ((sim_chips_stop(&chips, (uint32_t)avr->cycle) & 1u) && conv_period) {
            if (conv_period->active)
                region_end(conv_period);
            region_begin(conv_period);
        }
    }
    if (m.u.twi.msg & TWI_COND_START) {
        if (sim_chips_start(&chips, (uint8_t)(m.u.twi.addr >> 1), m.u.twi.addr & 1u,
                            (uint32_t)avr->cycle))
            avr_raise_irq(twi_in_irq, avr_twi_irq_msg(TWI_COND_ACK, m.u.twi.addr, 1));
    }
    if (m.u.twi.msg & TWI_COND_WRITE) {
        if (sim_chips_write_byte(&chips, m.u.twi.data, (uint32_t)avr->cycle))
            avr_raise_irq(twi_in_irq, avr_twi_irq_msg(TWI_COND_ACK, m.u.twi.addr, 1));
    }
    if (m.u.twi.msg & TWI_COND_READ) {
        if (chips.active && chips.read) {
            uint8_t b = sim_chips_read_byte(&chips, (uint32_t)avr->cycle);
            avr_raise_irq(twi_in_irq, avr_twi_irq_msg(TWI_COND_READ, m.u.twi.addr, b));
        }
    }
}

/* ---- UART ------------------------------------------------------------------ */
static void uart_feed(void)
{
    while (!uart_xoff && rx_pos < rx_len) {
        last_rx_byte = rx_buf[rx_pos];
        avr_raise_irq(uart_in_irq, rx_buf[rx_pos++]);
        last_rx_cycle = avr->cycle;
        /* simavr delivers it one 10-bit frame time after the previous one */
        rx_busy_until = (rx_busy_until > avr->cycle ? rx_busy_until : avr->cycle) +
                        (uint64_t)avr->frequency * 10u / UART_BAUD;
    }
    if (rx_pos == rx_len)
        rx_pos = rx_len = 0;
}

static void uart_out(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    /* an answer starts when the host was waiting; it may run on for a frame */
    if (last_rx_cycle > last_tx_cycle)
        reply_budget = REPLY_BYTES;
    else if (reply_budget > 0 && avr->cycle > tx_busy_until)
        reply_budget = 0; /* the UART went idle: the answer is complete */
    if (reply_budget > 0)
        reply_budget--;
    last_tx_cycle = avr->cycle;
    tx_busy_until = (tx_busy_until > avr->cycle ? tx_busy_until : avr->cycle) +
                    (uint64_t)avr->frequency * 10u / UART_BAUD;
    if (client_fd < 0) {
        tx_dropped++;
        return;
    }
    if (tx_len < sizeof(tx_buf))
        tx_buf[tx_len++] = (uint8_t)value;
    else
        tx_dropped++;
}

static void uart_xon(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    uart_xoff = 0;
    uart_feed();
}

static void uart_xoff_cb(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    uart_xoff = 1;
}

static void drop_client(void)
{
    if (client_fd >= 0 && client_fd != pty_fd)
        close(client_fd);
    client_fd = -1;
    tx_len = 0;
    rx_len = rx_pos = 0;
}

static void accept_client(void)
{
    int one = 1;
    int fd = accept(listen_fd, NULL, NULL);
    if (fd < 0)
        return;
    if (client_fd >= 0)
        drop_client();
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    client_fd = fd;
}

static void flush_tx(void)
{
    size_t off = 0;
    while (client_fd >= 0 && off < tx_len) {
        ssize_t n = write(client_fd, tx_buf + off, tx_len - off);
        if (n > 0) {
            off += (size_t)n;
        } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            break; /* keep the rest for the next poll */
        } else if (n < 0 && errno == EINTR) {
            continue;
        } else {
            drop_client();
            return;
        }
    }
    if (off > 0) {
        memmove(tx_buf, tx_buf + off, tx_len - off);
        tx_len -= off;
    }
}

/* ---- control channel --------------------------------------------------------- */
/* "[a, b, ...]" of one field of each chamber's sensor into buf. */
static void state_list(char *buf, size_t cap, int what)
{
    size_t pos = 0;
    uint8_t i;
    buf[pos++] = '[';
    for (i = 0; i < chips.n_sensors && pos + 16u < cap; i++) {
        unsigned v = what == 0 ? (unsigned)chips.s[i].p_cpa
                   : what == 1 ? (unsigned)chips.s[i].fault : (unsigned)chips.s[i].conversions;
        pos += (size_t)snprintf(buf + pos, cap - pos, i ? ", %u" : "%u", v);
    }
    buf[pos++] = ']';
    buf[pos] = '\0';
}

static void print_state(void)
{
    char p[160], f[160], c[160];
    state_list(p, sizeof p, 0);
    state_list(f, sizeof f, 1);
    state_list(c, sizeof c, 2);
    say("{\"cycle\": %llu, \"mux_ctrl\": %u, \"mux_fault\": %u, "
        "\"p_cpa\": %s, \"fault\": %s, "
        "\"conversions\": %s, \"i2c_starts\": %u, \"i2c_write_starts\": %u, "
        "\"i2c_bytes\": %u, "
        "\"tx_dropped\": %llu}",
        (unsigned long long)avr->cycle, chips.mux_ctrl, chips.mux_fault, p, f, c,
        chips.n_start, chips.n_start_write, chips.n_bytes, (unsigned long long)tx_dropped);
}

static void control_command(char *line)
{
    unsigned a = 0;
    unsigned long b = 0;
    char cmd = line[0];
    int n;
    switch (cmd) {
    case 'p':
        n = sscanf(line + 1, "%u %lu", &a, &b);
        if (n != 2 || a > 0xFFu || b > 0xFFFFFFFFUL ||
            sim_chips_set_pressure(&chips, (uint8_t)a, (uint32_t)b))
            say("err usage: p CHAMBER(0..n-1) CPA");
        else
            say("ok");
        break;
    case 'f':
        n = sscanf(line + 1, "%u %lu", &a, &b);
        if (n != 2 || a > 0xFFu || b > 0xFFu || sim_chips_set_fault(&chips, (uint8_t)a, (uint8_t)b))
            say("err usage: f TARGET(0..n-1 sensor, n mux) KIND");
        else
            say("ok");
        break;
    case 's': print_state(); break;
    case 'c': print_stats(); break;
    case 'z': stats_reset(); say("ok"); break;
    case 'q': quit_requested = 1; say("ok"); break;
    case '\0': break;
    default: say("err unknown command"); break;
    }
}

static void read_control(void)
{
    char buf[256];
    ssize_t n = read(STDIN_FILENO, buf, sizeof(buf));
    ssize_t i;
    if (n == 0) {
        quit_requested = 1;
        return;
    }
    for (i = 0; i < n; i++) {
        if (buf[i] == '\n' || buf[i] == '\r') {
            ctl_line[ctl_len] = '\0';
            control_command(ctl_line);
            ctl_len = 0;
        } else if (ctl_len < sizeof(ctl_line) - 1) {
            ctl_line[ctl_len++] = buf[i];
        }
    }
}

/* Wait up to timeout_ns for host input; handle whatever is ready. */
static void io_poll(int64_t timeout_ns)
{
    struct pollfd fds[3];
    struct timespec ts;
    int nf = 0, i_ctl, i_lis = -1, i_cli = -1;
    fds[nf].fd = STDIN_FILENO;
    fds[nf].events = POLLIN;
    i_ctl = nf++;
    if (client_fd < 0 && pty_fd >= 0) {
        /* a pty master reports POLLHUP while no one has the slave open: look
         * without waiting on it, and wait at most 5 ms before looking again */
        struct pollfd pf;
        pf.fd = pty_fd;
        pf.events = POLLIN;
        if (poll(&pf, 1, 0) >= 0 && !(pf.revents & POLLHUP))
            client_fd = pty_fd;
        else if (timeout_ns > 5000000)
            timeout_ns = 5000000;
    }
    if (client_fd < 0) {
        if (pty_fd < 0) {
            fds[nf].fd = listen_fd;
            fds[nf].events = POLLIN;
            i_lis = nf++;
        }
    } else {
        fds[nf].fd = client_fd;
        /* read from the host only when simavr can take the bytes */
        fds[nf].events = (short)((rx_len == 0 ? POLLIN : 0) | (tx_len ? POLLOUT : 0));
        i_cli = nf++;
    }
    if (timeout_ns < 0)
        timeout_ns = 0;
    ts.tv_sec = (time_t)(timeout_ns / 1000000000);
    ts.tv_nsec = (long)(timeout_ns % 1000000000);
    if (tx_len)
        flush_tx();
    if (ppoll(fds, (nfds_t)nf, &ts, NULL) <= 0)
        return;
    if (fds[i_ctl].revents & (POLLIN | POLLHUP | POLLERR))
        read_control();
    if (i_lis >= 0 && (fds[i_lis].revents & POLLIN))
        accept_client();
    if (i_cli >= 0 && client_fd >= 0) {
        if (fds[i_cli].revents & POLLIN) {
            ssize_t n = read(client_fd, rx_buf, sizeof(rx_buf));
            if (n > 0) {
                rx_len = (size_t)n;
                rx_pos = 0;
                uart_feed();
            } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
                drop_client(); /* closed (a pty slave closed: EIO) */
            }
        } else if (fds[i_cli].revents & (POLLHUP | POLLERR)) {
            drop_client();
        }
        if (client_fd >= 0 && (fds[i_cli].revents & POLLOUT))
            flush_tx();
    }
}

/* ---- time ------------------------------------------------------------------ */
static uint64_t wall0_ns, cycle0;
static int64_t sleep_debt_ns;
static uint64_t next_poll;
#define POLL_CYCLES 4096u
#define SLEEP_SLICE_NS 500000

static uint64_t wall_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec;
}

static int64_t ahead_ns(uint64_t at_cycle)
{
    uint64_t d = at_cycle - cycle0;
    uint64_t sim_ns = d / avr->frequency * 1000000000u + d % avr->frequency * 1000000000u /
                                                             avr->frequency;
    return (int64_t)(sim_ns - (wall_ns() - wall0_ns));
}

/* The CPU sleeps (SLEEP until the next interrupt, how_long cycles at most).
 * Pacing: a sleep lasts as long on the wall clock as in simulated time (so an
 * idle or streaming board keeps real time and costs no host CPU), minus any
 * lead the simulation lost earlier; computation runs at full simulator speed.
 * Sleeps are not waited for while simavr's UART still delivers received bytes
 * at the baud rate, while the host awaits an answer (its last byte ended a
 * frame, 0x00, and is newer than the device's last byte; for at most
 * HOST_WAIT_S of simulated time; so the firmware's inter-byte timeout inside a
 * frame still runs in real time), nor
 * while that answer (up to REPLY_BYTES) is being sent: a request is served at
 * full simulator speed, an idle or streaming board keeps real time. Any host
 * input ends a wait early.
 */
static void on_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    int64_t ahead;
    sleep_cycles += how_long + 1;
    if (fast_mode || a->cycle < rx_busy_until || (reply_budget > 0 && a->cycle < tx_busy_until) ||
        (last_rx_cycle > last_tx_cycle && last_rx_byte == 0x00 &&
         a->cycle - last_rx_cycle < (uint64_t)a->frequency * HOST_WAIT_S)) {
        sleep_debt_ns = 0;
        if (a->cycle >= next_poll) {
            io_poll(0);
            next_poll = a->cycle + POLL_CYCLES;
        }
        return;
    }
    /* simavr sleeps only until its next cycle timer (often tens of cycles):
     * wait in slices of at least SLEEP_SLICE_NS to keep syscalls rare */
    sleep_debt_ns += (int64_t)((how_long + 1) * 1000000000u / a->frequency);
    if (sleep_debt_ns < SLEEP_SLICE_NS) {
        if (a->cycle >= next_poll) {
            io_poll(0);
            next_poll = a->cycle + POLL_CYCLES;
        }
        return;
    }
    ahead = ahead_ns(a->cycle + how_long);
    if (ahead > sleep_debt_ns)
        ahead = sleep_debt_ns;
    sleep_debt_ns = 0;
    io_poll(ahead);
    next_poll = a->cycle + POLL_CYCLES;
}

static int load_firmware(const char *path, uint32_t freq)
{
    size_t len = strlen(path);
    if (len > 4 && strcmp(path + len - 4, ".hex") == 0) {
        ihex_chunk_p chunks = NULL;
        int n = read_ihex_chunks(path, &chunks), i;
        if (n <= 0)
            return -1;
        for (i = 0; i < n; i++) {
            if (chunks[i].baseaddr + chunks[i].size > avr->flashend + 1u) {
                free_ihex_chunks(chunks);
                return -1;
            }
            memcpy(avr->flash + chunks[i].baseaddr, chunks[i].data, chunks[i].size);
            if (chunks[i].baseaddr + chunks[i].size > avr->codeend)
                avr->codeend = chunks[i].baseaddr + chunks[i].size;
        }
        free_ihex_chunks(chunks);
        avr->frequency = freq;
        return 0;
    } else {
        /* elf_firmware_t ends with optional fields whose presence depends on
         * how libsimavr was built: give it room. */
        static union { elf_firmware_t f; uint8_t pad[sizeof(elf_firmware_t) + 4096]; } fw;
        memset(&fw, 0, sizeof(fw));
        if (elf_read_firmware(path, &fw.f) != 0)
            return -1;
        fw.f.frequency = freq;
        snprintf(fw.f.mmcu, sizeof(fw.f.mmcu), "atmega328p");
        avr_load_firmware(avr, &fw.f);
        avr->frequency = freq;
        return 0;
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: simavr_runner [--port N | --pty] [--freq HZ] [--fast] "
                    "[--chambers P1,...,PN] [--func NAME=ADDR]... FIRMWARE.elf|FIRMWARE.hex\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *fw = NULL;
    int port = 0, i, use_pty = 0;
    uint32_t freq = 16000000;
    uint32_t flags = 0;
    uint8_t cup_ports[SIM_MAX_SENSORS] = { 0, 1, 2, 3 }, n_cup = 4;
    struct sockaddr_in sa;
    socklen_t sl = sizeof(sa);
    int one = 1;

    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--port") && i + 1 < argc) {
            port = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--freq") && i + 1 < argc) {
            freq = (uint32_t)strtoul(argv[++i], NULL, 0);
        } else if (!strcmp(argv[i], "--pty")) {
            use_pty = 1;
        } else if (!strcmp(argv[i], "--chambers") && i + 1 < argc) {
            /* the cup: one mux port per chamber, chamber 1 first */
            const char *t = argv[++i];
            unsigned v;
            int used = 0;
            n_cup = 0;
            while (n_cup < SIM_MAX_SENSORS &&
                   sscanf(t, n_cup ? ",%u%n" : "%u%n", &v, &used) == 1 && v < 256u) {
                cup_ports[n_cup++] = (uint8_t)v;
                t += used;
            }
            if (*t != '\0')
                usage();
        } else if (!strcmp(argv[i], "--fast")) {
            fast_mode = 1;
        } else if (!strcmp(argv[i], "--func") && i + 1 < argc) {
            char *eq = strchr(argv[++i], '=');
            region_t *r;
            if (!eq || n_regions != n_funcs)
                usage();
            *eq = '\0';
            r = new_region(argv[i]);
            if (!r)
                usage();
            r->addr = (uint32_t)strtoul(eq + 1, NULL, 0);
            n_funcs++;
        } else if (argv[i][0] == '-') {
            usage();
        } else {
            fw = argv[i];
        }
    }
    if (!fw || freq == 0)
        usage();
    signal(SIGPIPE, SIG_IGN);
    setvbuf(stdout, NULL, _IOLBF, 0);
    avr_global_logger_set(logger);

    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "simavr_runner: atmega328p not supported by libsimavr\n");
        return 1;
    }
    avr_init(avr);
    avr->log = LOG_ERROR;
    if (load_firmware(fw, freq) != 0) {
        fprintf(stderr, "simavr_runner: cannot load firmware %s\n", fw);
        return 1;
    }
    avr->sleep = on_sleep;
    /* MPRLS conversion time: about 5 ms (Honeywell MPRLS datasheet) */
    if (sim_chips_init_n(&chips, (uint32_t)(freq / 200u), n_cup, cup_ports) != 0) {
        fprintf(stderr, "simavr_runner: --chambers: 3..8 distinct ports 0..7\n");
        return 2;
    }

    /* UART0: no console echo to stdout, no simavr sleeping on RX polls */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in_irq = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            uart_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            uart_xoff_cb, NULL);
    twi_in_irq = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
                            twi_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_STATUS),
                            twi_status, NULL);
    conv_period = new_region("conv_period");
    avr_register_io_write(avr, GPIOR0_ADDR, gpior0_write, NULL);
    avr_register_io_write(avr, GPIOR1_ADDR, gpior1_write, NULL);
    avr_register_io_write(avr, GPIOR2_ADDR, gpior2_write, NULL);

    if (use_pty) {
        int slave = -1;
        struct termios tio;
        const char *name;
        if (openpty(&pty_fd, &slave, NULL, NULL, NULL) != 0) {
            fprintf(stderr, "simavr_runner: openpty: %s\n", strerror(errno));
            return 1;
        }
        if (tcgetattr(slave, &tio) == 0) {
            cfmakeraw(&tio);
            tcsetattr(slave, TCSANOW, &tio);
        }
        name = ttyname(slave);
        fcntl(pty_fd, F_SETFL, fcntl(pty_fd, F_GETFL) | O_NONBLOCK);
        say("ready uart=%s", name ? name : "?");
        close(slave);
    } else {
        listen_fd = socket(AF_INET, SOCK_STREAM, 0);
        setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
        memset(&sa, 0, sizeof(sa));
        sa.sin_family = AF_INET;
        sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        sa.sin_port = htons((uint16_t)port);
        if (listen_fd < 0 || bind(listen_fd, (struct sockaddr *)&sa, sizeof(sa)) != 0 ||
            listen(listen_fd, 4) != 0 || getsockname(listen_fd, (struct sockaddr *)&sa, &sl) != 0) {
            fprintf(stderr, "simavr_runner: cannot listen on 127.0.0.1:%d: %s\n", port,
                    strerror(errno));
            return 1;
        }
        say("ready uart=socket://127.0.0.1:%u", (unsigned)ntohs(sa.sin_port));
    }

    /* The CPU starts with the first connection, so no start-up output is lost. */
    while (client_fd < 0 && !quit_requested)
        io_poll(100000000); /* pty: looks every 5 ms */
    wall0_ns = wall_ns();
    cycle0 = avr->cycle;

    while (!quit_requested) {
        uint32_t prev_pc = avr->pc;
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "simavr_runner: CPU %s at pc 0x%04x, cycle %llu\n",
                    state == cpu_Done ? "stopped" : "crashed", avr->pc,
                    (unsigned long long)avr->cycle);
            break;
        }
        track(prev_pc);
        if (avr->cycle >= next_poll) {
            io_poll(0);
            next_poll = avr->cycle + POLL_CYCLES;
        }
    }
    if (tx_len)
        flush_tx();
    return quit_requested ? 0 : 1;
}

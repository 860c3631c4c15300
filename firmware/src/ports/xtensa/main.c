/*
 * The Xtensa test image: the C core and the model header under qemu-system-xtensa, driven
 * over QEMU's semihosting stdin/stdout (docs/firmware.md, "Xtensa builds").
 *
 * At start it runs the header's self-test and writes one text line
 *     smartcup-xtensa abi=<call0|windowed> selftest=<failing vectors> first=<index, 255 =
 *     none> hash=<model hash, 16 hex digits> trace_len=<SC_MODEL_TRACE_LEN>\n
 * then serves requests until end of input. A request is a header of two little-endian
 * uint32 (op, n) and n input records; the image writes n output records (little-endian):
 *   op 1 PREDICT  in  int32 g[4] (cPa), uint32 deadband (cPa)              20 bytes
 *                 out uint16 sc_eq1_predict(g, deadband), sc_mlp_predict(g),
 *                     sc_mlp_predict_ref(g), sc_mlp_predict_flags(g, &f); uint8 f;
 *                     3 zero bytes                                          12 bytes
 *   op 2 TRACE    in  int32 g[4]                                            16 bytes
 *                 out int32 sc_mlp_trace(g)[0 .. SC_MODEL_TRACE_LEN - 1]
 *   op 3 COUNT    in  int32 g[4]                                            16 bytes
 *                 out uint16 sc_eq1_predict(g, 0), sc_mlp_predict(g); uint32 the
 *                     instructions of each call (ICOUNT, below)             12 bytes
 *   op 4 HELPERS  in  uint64 a, b (b's low word not 0)                      16 bytes
 *                 out uint64 __muldi3(a, b); uint32 __udivsi3(a, b), __umodsi3(a, b);
 *                     int32 __divsi3(a, b), __modsi3(a, b) (low words)     24 bytes
 * Exit status (sc_xt_abi.h): 0 when the self-test passed and every request was served,
 * 1 self-test failed, 2 unknown op or truncated input, 3 trap, 4 write failed.
 *
 * Instruction counts: the ICOUNT debug register counts the instructions issued at every
 * level (exception handlers included). A count is ICOUNT after the call statement minus
 * ICOUNT before it, minus the same difference over an empty statement (measured at the
 * start of each COUNT request): the argument set-up, the call, the function with every
 * callee, the window overflow/underflow handlers the call triggers (windowed ABI; how many
 * depends on the caller's call depth, here sc_xt_main -> serve_count) and the return.
 */
#include <stddef.h>
#include <stdint.h>

#include "sc_xt_abi.h"
#include "smartcup.h"
#include "smartcup_model.h"

uint32_t sc_xt_simcall(uint32_t call, uint32_t a, uint32_t b, uint32_t c);
void sc_xt_icount_on(void);
void sc_xt_icount_off(void);
uint32_t sc_xt_icount(void);
int sc_xt_main(void);

/* libgcc's integer helpers (sc_xt_libgcc.c), called directly by the HELPERS request */
unsigned long long __muldi3(unsigned long long a, unsigned long long b);
unsigned int __udivsi3(unsigned int a, unsigned int b);
unsigned int __umodsi3(unsigned int a, unsigned int b);
int __divsi3(int a, int b);
int __modsi3(int a, int b);

#define OP_PREDICT 1u
#define OP_TRACE 2u
#define OP_COUNT 3u
#define OP_HELPERS 4u

static uint8_t in_buf[1024];
static uint32_t in_len, in_pos;
static uint8_t out_buf[1024];
static uint32_t out_len;
static int io_failed;

static void flush_out(void)
{
    uint32_t done = 0;
    while (done < out_len && !io_failed) {
        uint32_t r = sc_xt_simcall(SC_XT_SYS_WRITE, 1u, (uint32_t)(uintptr_t)(out_buf + done),
                                   out_len - done);
        if (r == 0u || r > out_len - done) {
            io_failed = 1;
        } else {
            done += r;
        }
    }
    out_len = 0;
}

static void put_bytes(const uint8_t *p, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        if (out_len == sizeof out_buf) {
            flush_out();
        }
        out_buf[out_len++] = p[i];
    }
}

static void put_u16(uint16_t v)
{
    uint8_t b[2];
    b[0] = (uint8_t)(v & 0xFFu);
    b[1] = (uint8_t)(v >> 8);
    put_bytes(b, 2);
}

static void put_u32(uint32_t v)
{
    uint8_t b[4];
    uint32_t i;
    for (i = 0; i < 4u; i++) {
        b[i] = (uint8_t)((v >> (8u * i)) & 0xFFu);
    }
    put_bytes(b, 4);
}

static void put_text(const char *s)
{
    while (*s != '\0') {
        put_bytes((const uint8_t *)s, 1);
        s++;
    }
}

static void put_dec(uint32_t v)
{
    char d[11];
    int k = 10;
    d[k] = '\0';
    do {
        k--;
        d[k] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u && k > 0);
    put_text(&d[k]);
}

/* Reads exactly n bytes; 0 at end of input (or a short final read). */
static int get_bytes(uint8_t *p, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        if (in_pos == in_len) {
            uint32_t r = sc_xt_simcall(SC_XT_SYS_READ, 0u, (uint32_t)(uintptr_t)in_buf,
                                       (uint32_t)sizeof in_buf);
            if (r == 0u || r > sizeof in_buf) {
                return 0;
            }
            in_len = r;
            in_pos = 0;
        }
        p[i] = in_buf[in_pos++];
    }
    return 1;
}

static uint32_t le32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) |
           ((uint32_t)b[3] << 24);
}

/* int32 from its two's-complement bits, without an implementation-defined conversion */
static int32_t as_i32(uint32_t u)
{
    if (u <= 0x7FFFFFFFu) {
        return (int32_t)u;
    }
    return (int32_t)(u - 0x80000000u) - 0x7FFFFFFF - 1;
}

static uint32_t as_u32(int32_t v)
{
    return v >= 0 ? (uint32_t)v : (uint32_t)(v + 0x7FFFFFFF + 1) + 0x80000000u;
}

static int get_g(int32_t g[4])
{
    uint8_t b[16];
    uint32_t k;
    if (!get_bytes(b, sizeof b)) {
        return 0;
    }
    for (k = 0; k < 4u; k++) {
        g[k] = as_i32(le32(&b[4u * k]));
    }
    return 1;
}

static int serve_predict(uint32_t n)
{
    uint32_t v;
    for (v = 0; v < n; v++) {
        int32_t g[4];
        uint8_t b[4], flags = 0;
        uint16_t eq1, mlp, ref, mlp_f;
        if (!get_g(g) || !get_bytes(b, sizeof b)) {
            return 0;
        }
        eq1 = sc_eq1_predict(g, le32(b));
        mlp = sc_mlp_predict(g);
        ref = sc_mlp_predict_ref(g);
        mlp_f = sc_mlp_predict_flags(g, &flags);
        put_u16(eq1);
        put_u16(mlp);
        put_u16(ref);
        put_u16(mlp_f);
        put_bytes(&flags, 1);
        put_bytes((const uint8_t *)"\0\0\0", 3);
    }
    return 1;
}

static int serve_trace(uint32_t n)
{
    uint32_t v, k;
    for (v = 0; v < n; v++) {
        int32_t g[4], t[SC_MODEL_TRACE_LEN];
        if (!get_g(g)) {
            return 0;
        }
        (void)sc_mlp_trace(g, t, SC_MODEL_TRACE_LEN);
        for (k = 0; k < SC_MODEL_TRACE_LEN; k++) {
            put_u32(as_u32(t[k]));
        }
    }
    return 1;
}

static int serve_count(uint32_t n)
{
    uint32_t v, t0, t1, base;
    sc_xt_icount_on();
    t0 = sc_xt_icount();
    t1 = sc_xt_icount();
    base = t1 - t0;
    for (v = 0; v < n; v++) {
        int32_t g[4];
        uint16_t eq1, mlp;
        uint32_t n_eq1, n_mlp;
        if (!get_g(g)) {
            sc_xt_icount_off();
            return 0;
        }
        t0 = sc_xt_icount();
        eq1 = sc_eq1_predict(g, 0);
        t1 = sc_xt_icount();
        n_eq1 = t1 - t0 - base;
        t0 = sc_xt_icount();
        mlp = sc_mlp_predict(g);
        t1 = sc_xt_icount();
        n_mlp = t1 - t0 - base;
        put_u16(eq1);
        put_u16(mlp);
        put_u32(n_eq1);
        put_u32(n_mlp);
    }
    sc_xt_icount_off();
    return 1;
}

static int serve_helpers(uint32_t n)
{
    uint32_t v;
    for (v = 0; v < n; v++) {
        uint8_t b[16];
        unsigned long long a, d, p;
        uint32_t alo, dlo;
        if (!get_bytes(b, sizeof b)) {
            return 0;
        }
        alo = le32(b);
        dlo = le32(&b[8]);
        a = ((unsigned long long)le32(&b[4]) << 32) | alo;
        d = ((unsigned long long)le32(&b[12]) << 32) | dlo;
        if (dlo == 0u) {
            return 0;
        }
        p = __muldi3(a, d);
        put_u32((uint32_t)(p & 0xFFFFFFFFu));
        put_u32((uint32_t)(p >> 32));
        put_u32(__udivsi3(alo, dlo));
        put_u32(__umodsi3(alo, dlo));
        put_u32(as_u32(__divsi3(as_i32(alo), as_i32(dlo))));
        put_u32(as_u32(__modsi3(as_i32(alo), as_i32(dlo))));
    }
    return 1;
}

int sc_xt_main(void)
{
    sc_model_info_t info;
    uint8_t first = 0, fails;
    uint32_t k;
    static const char hex[] = "0123456789abcdef";

    fails = sc_selftest(&first);
    sc_model_info(&info);
#if defined(__XTENSA_CALL0_ABI__)
    put_text("smartcup-xtensa abi=call0 selftest=");
#else
    put_text("smartcup-xtensa abi=windowed selftest=");
#endif
    put_dec(fails);
    put_text(" first=");
    put_dec(first);
    put_text(" hash=");
    for (k = 0; k < 8u; k++) {
        put_bytes((const uint8_t *)&hex[info.hash[k] >> 4], 1);
        put_bytes((const uint8_t *)&hex[info.hash[k] & 0x0Fu], 1);
    }
    put_text(" trace_len=");
    put_dec(info.trace_len);
    put_text("\n");
    flush_out();
    for (;;) {
        uint8_t h[8];
        uint32_t op, n;
        int ok;
        if (!get_bytes(h, sizeof h)) {
            break;
        }
        op = le32(h);
        n = le32(&h[4]);
        if (op == OP_PREDICT) {
            ok = serve_predict(n);
        } else if (op == OP_TRACE) {
            ok = serve_trace(n);
        } else if (op == OP_COUNT) {
            ok = serve_count(n);
        } else if (op == OP_HELPERS) {
            ok = serve_helpers(n);
        } else {
            ok = 0;
        }
        flush_out();
        if (!ok) {
            return SC_XT_EXIT_BAD_INPUT;
        }
    }
    flush_out();
    if (io_failed) {
        return SC_XT_EXIT_IO;
    }
    return fails != 0 ? SC_XT_EXIT_SELFTEST : SC_XT_EXIT_OK;
}

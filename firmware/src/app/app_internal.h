/*
 * Internal interfaces between the parts of the application core (app.c,
 * sensors.c, frame.c, dispatch.c). Not for ports: ports use app.h only.
 * Fuzzers and unit tests may use the entry points marked "entry point".
 */
#ifndef SMARTCUP_APP_INTERNAL_H
#define SMARTCUP_APP_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "sc_cupstate.h"
#include "sc_proto.h"
#include "sc_status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SC_N_CH 4u
#define SC_REPLY_MAX SC_INFO_LEN /* largest reply built in the reply buffer (INFO) */

/* Error and traffic counters (sc_counters_t, INFO's `counters` field). */
extern sc_counters_t sc_counters;
/* The one output buffer (dispatch replies, stream records, text lines):
 * single-threaded, every user builds and sends before returning. */
extern uint8_t sc_txbuf[SC_REPLY_MAX];

/* ---- frame.c: receiver and sender ---------------------------------------- */
void sc_rx_reset(void);
/* Entry point: feeds one received byte (now_ms = hal_millis()). */
void sc_rx_byte(uint8_t b, uint32_t now_ms);
/* Applies the inter-byte timeout without a byte (called from app_poll). */
void sc_rx_tick(uint32_t now_ms);
/* Sends 0x00 | COBS(0x00 cmd seq payload crc) | 0x00 through hal_uart_write. */
void sc_send_frame(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len);
void sc_send_error(uint8_t seq, uint8_t code, uint8_t bad_cmd);

/* ---- dispatch.c ---------------------------------------------------------- */
/* Entry point: a decoded raw frame (sync, cmd, seq, payload, crc LE): checks
 * length, CRC and sync, then dispatches. Always sends exactly one reply, or
 * defers it (SAMPLE, TARE averaging). */
void sc_dispatch(const uint8_t *raw, size_t len);
/* Entry point: dispatches a frame whose CRC was already checked. */
void sc_dispatch_cmd(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len);

/* ---- app.c: state the dispatcher works on -------------------------------- */
typedef struct {
    uint32_t cycle;          /* cycle number */
    uint32_t t_ms;           /* hal_millis() at the end of the cycle */
    uint32_t p_cpa[SC_N_CH]; /* absolute, 0 if invalid */
    int32_t g_cpa[SC_N_CH];  /* gauge, unclamped, 0 if invalid or untared */
    uint8_t raw_status[SC_N_CH];
    uint8_t valid;           /* bit i = chamber i valid */
    uint8_t cup;             /* cup-state byte: SC_STATE_* | SC_CUP_* flags */
    uint16_t status;
    uint16_t eq1;
    uint16_t mlp;
} sc_sample_t;

typedef struct {
    uint8_t text_stream;
    uint8_t bin_stream;
    uint8_t bin_decim;
    uint8_t bin_phase;
    uint8_t bin_seq;
    uint32_t bin_sent;
    uint8_t tared;
    uint8_t auto_tared;    /* the tare in force is the automatic one */
    int32_t tare[SC_N_CH];
    uint32_t deadband_cpa;
    uint32_t contact_cpa;  /* cup-state thresholds (sc_cupstate.h) */
    uint32_t seal_cpa;
    /* deferred SAMPLE */
    uint8_t sample_pending;
    uint8_t sample_seq;
    uint32_t sample_after; /* reply with the first cycle whose number > this */
    /* deferred averaging TARE; while no tare is in force and none is pending,
     * tare_got/tare_sum collect the automatic tare's window instead */
    uint8_t tare_pending;  /* 0 none, 1 binary request, 2 text 't' */
    uint8_t tare_seq;
    uint8_t tare_n;
    uint8_t tare_got;
    uint8_t tare_tries;
    uint32_t tare_after;
    uint32_t tare_sum[SC_N_CH];
} sc_app_t;
extern sc_app_t sc_app;

void app_text_command(uint8_t b);
/* Cycle number of the cycle now running or about to start: a request made now
 * is served by cycles numbered > app_cycles_started(). */
uint32_t app_cycles_started(void);
void app_start_tare(uint8_t n, uint8_t how, uint8_t seq);
void app_encode_record(const sc_sample_t *s, uint8_t out[SC_RECORD_LEN]);
/* Cup state (SC_STATE_*) of gauge pressures g (all four valid, tared). */
uint8_t app_classify(const int32_t g[SC_N_CH], uint32_t contact_cpa, uint32_t seal_cpa);
/* 1 if four averaged absolute pressures may be taken as the automatic tare. */
int app_auto_tare_plausible(const int32_t mean[SC_N_CH]);

/* ---- app_core.c: the model/core facts INFO reports ----------------------- */
typedef struct {
    uint8_t core_version[3];
    uint8_t hash[8];
    uint8_t format_version;
    uint8_t head;
    uint8_t n_layers;
    uint8_t dims[8];
    uint16_t trace_len;
    uint8_t n_tests;
} app_core_info_t;
void app_core_info(app_core_info_t *info);
/* Fills n (test vectors) and passed; returns the first failing index or 0xFF. */
uint8_t app_core_selftest(uint16_t *n, uint16_t *passed);
/* 1 if TRACE is built in (enough RAM for the whole trace vector). */
int app_core_trace_supported(void);
/* Runs the MLP trace; returns the trace length and points *vals at a static
 * buffer holding it, or 0 if unsupported. */
uint16_t app_core_trace(const int32_t g[SC_N_CH], const int32_t **vals);

/* ---- little-endian helpers ------------------------------------------------ */
static inline void sc_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static inline void sc_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
static inline uint16_t sc_get_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}
static inline uint32_t sc_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}
/* Two's complement without implementation-defined conversion. */
static inline int32_t sc_get_i32(const uint8_t *p)
{
    uint32_t u = sc_get_u32(p);
    if (u & 0x80000000u) {
        return -(int32_t)(~u) - 1;
    }
    return (int32_t)u;
}
static inline void sc_put_i32(uint8_t *p, int32_t v)
{
    sc_put_u32(p, (uint32_t)v);
}

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_APP_INTERNAL_H */

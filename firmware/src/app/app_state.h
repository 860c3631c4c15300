/*
 * The application's state: one struct, sc_app_t, owned by app.c (one static
 * instance) and handed by pointer to the dispatcher; the frame layer and the
 * sensor cycle get pointers to their parts. Nothing else in the application
 * keeps state between calls. Plain header: types and small helpers on them.
 *
 * Layers, each using only the ones below it:
 *   app.c       main loop, sensor cycle results, streams, deferred replies, LED
 *   dispatch.c  one command frame -> acts on sc_app_t, builds the reply
 *   frame.c     receiver, raw-frame checks, COBS sender (through a write callback)
 *   sensors.c   non-blocking sensor cycle (mprls.c, pca9546a.c over hal.h)
 *   app_core.c  the C core's facts (INFO, SELFTEST, TRACE)
 *   cobs.c, crc16.c, sc_bytes.h, sc_proto.h, sc_status.h, sc_cupstate.h
 */
#ifndef SMARTCUP_APP_STATE_H
#define SMARTCUP_APP_STATE_H

#include <stdint.h>

#include "frame.h"
#include "sc_chambers.h"
#include "sc_cupstate.h"
#include "sc_proto.h"
#include "sc_status.h"
#include "sensors.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SC_REPLY_MAX SC_INFO_LEN /* largest reply built in the reply buffer (INFO) */

/* How a pending averaging TARE was asked for (sc_app_t.tare_pending). */
#define SC_TARE_NONE 0u
#define SC_TARE_BINARY 1u /* a TARE frame: the reply is a frame */
#define SC_TARE_TEXT 2u   /* the text command 't': the reply is a text line */

/* One sensor cycle's results (a record, docs/protocol.md "Records"). */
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

typedef struct sc_app_state {
    uint8_t text_stream;
    uint8_t text_ext;      /* the text stream prints the extended line */
    uint8_t bin_stream;
    uint8_t bin_decim;
    uint8_t bin_phase;
    uint8_t bin_seq;
    uint8_t tared;
    uint8_t auto_tared;    /* the tare in force is the automatic one */
    uint8_t led_state;
    uint32_t led_t;        /* hal_millis() of the last LED change */
    uint32_t bin_sent;
    int32_t tare[SC_N_CH];
    uint32_t deadband_cpa;
    uint32_t contact_cpa;  /* cup-state thresholds (sc_cupstate.h) */
    uint32_t seal_cpa;
    /* deferred SAMPLE */
    uint8_t sample_pending;
    uint8_t sample_seq;
    uint32_t sample_after; /* reply with the first cycle whose number > this */
    /* deferred POLICY_STEP: served by the first cycle whose number > policy_after */
    uint8_t policy_pending;
    uint8_t policy_seq;
    uint32_t policy_after;
    /* deferred averaging TARE; while no tare is in force and none is pending,
     * tare_got/tare_sum collect the automatic tare's window instead */
    uint8_t tare_pending;  /* SC_TARE_* */
    uint8_t tare_seq;
    uint8_t tare_n;
    uint8_t tare_got;
    uint8_t tare_tries;
    uint32_t tare_after;
    uint32_t tare_sum[SC_N_CH];
    /* sampling grid: cycle k of the grid starts at grid_t0 + k * 1000 / rate_hz ms */
    uint16_t rate_hz;      /* 0: cycles back to back */
    uint16_t grid_n;       /* next slot, < rate_hz (grid_t0 moves 1000 ms per rate_hz slots) */
    uint8_t grid_on;       /* the grid is running (cycles wanted since grid_t0) */
    uint32_t grid_t0;
    uint32_t missed;       /* slots skipped because a cycle started too late */
    uint32_t text_samples; /* text lines since the stream started */
    uint32_t text_t0;      /* hal_millis() when the text stream started */
    uint32_t read_errors[SC_N_CH]; /* cycles in which chamber i was invalid */
    /* The one output buffer (dispatch replies, stream records, text lines):
     * single-threaded, every user builds and sends before returning. Not the
     * last member, so the bounds sanitizer checks its size (a trailing array
     * would pass as a flexible one). */
    uint8_t tx[SC_REPLY_MAX];
    sc_counters_t counters; /* INFO's `counters` field */
    sc_sensors_t sensors;
    sc_link_t link;
} sc_app_t;

/* Cycle number of the cycle now running or about to start: a request made now
 * is served by cycles numbered > sc_app_cycles_started(). */
static inline uint32_t sc_app_cycles_started(const sc_app_t *a)
{
    return sc_sensors_started(&a->sensors);
}

/* Empties the averaging window (explicit or automatic tare). */
static inline void sc_app_tare_window_clear(sc_app_t *a)
{
    uint8_t i;
    a->tare_got = 0;
    for (i = 0; i < SC_N_CH; i++) {
        a->tare_sum[i] = 0;
    }
}

#ifdef __cplusplus
}
#endif

#endif /* SMARTCUP_APP_STATE_H */

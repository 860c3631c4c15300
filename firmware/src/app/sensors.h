#ifndef SMARTCUP_SENSORS_H
#define SMARTCUP_SENSORS_H
#include <stdint.h>

#include "sc_chambers.h"
#include "sc_proto.h"
/*
 * Non-blocking sensor cycle over the PCA9546A or PCA9548A + SC_N_CH MPRLS
 * (docs/protocol.md, "The sensor cycle"). Each call does one step and a bounded
 * number of I2C transactions (at most 2 SC_N_CH).
 */
#define SC_SENS_WAIT_MS 5u     /* conversion time before the first read */
#define SC_SENS_REPOLL_MS 1u   /* busy re-poll interval */
#define SC_SENS_TIMEOUT_MS 20u /* busy timeout after the start */

typedef struct {
    uint32_t p_cpa[SC_N_CH];     /* valid chambers only, else 0 */
    uint8_t raw_status[SC_N_CH]; /* last status byte read, 0xFF if none */
    uint8_t valid;          /* bit i: chamber i valid */
    uint16_t status;        /* SC_ST_* sensor bits incl. CHi_INVALID */
} sc_reading_t;

/* The cycle's state (owned by the caller; no file-scope state in sensors.c). */
typedef struct {
    sc_counters_t *counters; /* I2C, busy-timeout and status errors are counted here */
    uint32_t t_start, t_next;
    uint32_t started;        /* cycles started since init */
    uint8_t phase;
    uint8_t pending;         /* bit i: chamber i awaits a non-busy reading */
    uint8_t mux_ports;       /* SC_MUX_PORTS_PCA9546A or _PCA9548A */
    uint8_t port[SC_N_CH];      /* mux port of chamber i in the running cycle */
    uint8_t port_next[SC_N_CH]; /* ... from the next cycle on (sc_sensors_set_mux) */
    sc_reading_t cur;        /* the cycle in progress */
} sc_sensors_t;

/* The mux port of chamber i after reset: SC_MODEL_CHANNEL_MAP_INIT, the model's
 * channel map (a named table: the emulated boards' launchers read an image's cup from
 * it, its size is the chamber count). */
extern const uint8_t sc_channel_map[SC_N_CH];
/* After init: chamber i on mux port sc_channel_map[i], behind a PCA9546A
 * when SC_N_CH <= 4 and every such port is below 4, else a PCA9548A. */
void sc_sensors_init(sc_sensors_t *s, sc_counters_t *counters);
/* 1 while a cycle is in progress (started, not finished). */
int sc_sensors_busy(const sc_sensors_t *s);
/* Cycles started since init (the running one included). */
uint32_t sc_sensors_started(const sc_sensors_t *s);
/* Advances the cycle; starts a new one when idle. Returns 1 and fills *out
 * when a cycle just completed; with out NULL the reading stays in s->cur (no copy
 * on the caller's stack) until the next call. */
int sc_sensors_poll(sc_sensors_t *s, uint32_t now_ms, sc_reading_t *out);
/* Sets the mux type (ports: 4 or 8) and the port of each of the SC_N_CH chambers
 * (distinct, each < ports), in force from the next cycle that starts. 0, or -1
 * (nothing changed) for a value out of range. */
int sc_sensors_set_mux(sc_sensors_t *s, uint8_t ports, const uint8_t *port);
#endif

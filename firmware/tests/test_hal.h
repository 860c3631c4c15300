/* Test HAL and helpers for the C unit tests (firmware/tests/). */
#ifndef SMARTCUP_TEST_HAL_H
#define SMARTCUP_TEST_HAL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "sc_chambers.h"
#include "sc_status.h"

/* The tests run on an image of SC_N_CH chambers (3..8, on the mux ports of the model's
 * channel map): the valid mask with chamber i cleared, and the CHi_INVALID bits of a
 * valid mask (chambers 0..3 only: the status word has no bit for chambers 4..7). */
#define T_VALID_BUT(i) ((uint8_t)(SC_ALL_VALID & ~(1u << (i))))
#define T_INV_BITS(valid) ((uint16_t)(~(unsigned)(valid)&SC_ALL_VALID & SC_ST_CH_INVALID_MASK))

extern int t_failures;
extern int t_checks;
#define CHECK(c)                                                                   \
    do {                                                                           \
        t_checks++;                                                                \
        if (!(c)) {                                                                \
            t_failures++;                                                          \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c);  \
        }                                                                          \
    } while (0)
#define CHECK_EQ(a, b)                                                             \
    do {                                                                           \
        long long a_ = (long long)(a), b_ = (long long)(b);                        \
        t_checks++;                                                                \
        if (a_ != b_) {                                                            \
            t_failures++;                                                          \
            fprintf(stderr, "%s:%d: CHECK_EQ failed: %s = %lld, %s = %lld\n",     \
                    __FILE__, __LINE__, #a, a_, #b, b_);                           \
        }                                                                          \
    } while (0)

/* fake clock */
extern uint32_t t_now;
/* UART input queue and captured output */
void t_reset(void);            /* sim bus reset, clock 0, queues empty, app_init() */
void t_feed(const uint8_t *data, size_t len);
void t_feed_str(const char *s);
size_t t_out_len(void);
const uint8_t *t_out(void);
void t_out_clear(void);
extern int t_led;
/* Runs app_poll() advancing the clock by 1 ms per call, n times. */
void t_run_ms(uint32_t n);

/* Wire frame for a request; returns its length (into out, >= 260 bytes). */
size_t t_frame(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len, uint8_t *out);
void t_send(uint8_t cmd, uint8_t seq, const uint8_t *payload, size_t len);

/* Parses the captured output: frames (chunks starting 0x01) and text. */
typedef struct {
    uint8_t cmd, seq;
    uint8_t payload[256];
    size_t len;
} t_frame_t;
/* Number of good frames in the output; copies up to max into frames. Bad
 * frames (CRC/COBS) count in *bad if non-NULL. Text lines are appended to
 * text (NUL-terminated, capacity cap) if non-NULL. */
size_t t_parse(t_frame_t *frames, size_t max, size_t *bad, char *text, size_t cap);
/* The last good frame of the output (0 if none). */
int t_last_frame(t_frame_t *f);
/* Sends SAMPLE with seq, runs 15 ms and checks that the last frame is its record reply
 * (copied to f). */
void t_sample(t_frame_t *f, uint8_t seq);

/* deterministic PRNG */
uint32_t t_rand(void);
void t_srand(uint32_t s);

void test_cobs_crc(void);
void test_protocol(void);
void test_sensors(void);
void test_app(void);
void test_cupstate(void);

#endif

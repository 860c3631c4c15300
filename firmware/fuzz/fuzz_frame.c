/*
 * libFuzzer target: the frame receiver (src/app/frame.c; its state, the
 * application's sc_link_t, is checked after every byte) and the decode path
 * into the dispatcher, fed one byte at a time through app_rx_byte.
 *
 * Input: byte 0 = timing: if bit 7 is set, a pause longer than the 100 ms
 * inter-byte timeout precedes every byte whose index is a multiple of
 * (bits 0..5) + 1; the other bytes arrive 1 ms apart when bit 6 is set, else
 * all at the same millisecond. The rest is the byte stream.
 *
 * Invariants checked (beyond ASan/UBSan):
 *  - the receiver's length never exceeds its buffer, its state is one of three;
 *  - everything sent is a well-formed reply frame or text (fz_take_output);
 *  - a byte that does not end a frame produces no frame; a 0x00 that ends one
 *    produces exactly one reply: the framing error an independent decoder
 *    predicts (none while the text stream is on), or for a good frame a reply with its seq and cmd | 0x80 (or an
 *    error naming its cmd); only a SAMPLE / averaging TARE may defer it;
 *    PING echoes exactly, unknown commands get UNKNOWN_CMD;
 *  - after any input, a valid PING (after a 0x00) is answered exactly.
 */
#include <stdlib.h>

#include "app.h"
#include "app_state.h"
#include "fuzz_common.h"
#include "sim_bus.h"

static fz_frame_t frames[FZ_MAX_FRAMES];
static uint8_t model_buf[SC_MAX_ENCODED + 1];
static uint8_t raw[SC_MAX_ENCODED + 1];

static int deferrable(uint8_t cmd, size_t len)
{
    return (cmd == SC_CMD_SAMPLE && len == 0u) || (cmd == SC_CMD_TARE && len <= 1u);
}

static void expect_reply_to(const uint8_t *enc, size_t n, size_t nf)
{
    long r = fz_cobs_decode(enc, n, raw, sizeof raw);
    uint8_t err = 0;
    if (r < 0) {
        err = SC_ERR_BAD_COBS;
    } else if (r < 5) {
        err = SC_ERR_TOO_SHORT;
    } else if (fz_crc16(raw, (size_t)r - 2u) !=
               (uint16_t)(raw[r - 2] | (raw[r - 1] << 8))) {
        err = SC_ERR_BAD_CRC;
    } else if (raw[0] != 0u) {
        err = SC_ERR_BAD_SYNC;
    }
    if (err && app_state()->text_stream) {
        FZ_ASSERT(nf == 0u, "framing error answered while the text stream is on");
        return;
    }
    if (err) {
        FZ_ASSERT(nf == 1u, "framing error: not exactly one reply");
        FZ_ASSERT(frames[0].cmd == SC_CMD_ERROR && frames[0].seq == 0 &&
                      frames[0].payload[0] == err,
                  "framing error: wrong error reply");
        return;
    }
    {
        uint8_t cmd = raw[1], seq = raw[2];
        size_t plen = (size_t)r - 5u;
        if (nf == 0u) {
            FZ_ASSERT(deferrable(cmd, plen), "good frame got no reply");
            return;
        }
        FZ_ASSERT(nf == 1u, "good frame got more than one reply");
        FZ_ASSERT(frames[0].seq == seq, "reply seq differs from the request's");
        if (frames[0].cmd == SC_CMD_ERROR) {
            FZ_ASSERT(frames[0].payload[1] == cmd, "error reply names another cmd");
        } else {
            FZ_ASSERT(frames[0].cmd == (cmd | SC_REPLY_FLAG) && cmd < 0x80u,
                      "reply cmd is not request | 0x80");
        }
        if (cmd == 0u || cmd > SC_CMD_POLICY_STEP) {
            FZ_ASSERT(frames[0].cmd == SC_CMD_ERROR && frames[0].payload[0] == SC_ERR_UNKNOWN_CMD,
                      "unknown cmd not refused");
        }
        if (cmd == SC_CMD_PING) {
            FZ_ASSERT(fz_same_frame(&frames[0], SC_CMD_PING | SC_REPLY_FLAG, seq, &raw[3], plen),
                      "PING not echoed exactly");
        }
    }
}

static void reset_all(void)
{
    fz_now = 1000u;
    fz_out_len = 0;
    fz_in = NULL;
    sim_bus_reset();
    app_init();
    fz_take_output(frames, FZ_MAX_FRAMES); /* banner */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t cfg;
    size_t i, mlen = 0, nf;
    unsigned mstate = SC_RX_TEXT;
    uint32_t mlast = 0;
    uint8_t ping[24], wire[300];
    size_t plen = 0, wn;

    reset_all();
    if (size == 0u) {
        return 0;
    }
    cfg = data[0];
    mlast = fz_now;
    for (i = 1; i < size; i++) {
        uint8_t b = data[i];
        int ends = 0;
        if ((cfg & 0x80u) && ((i - 1u) % ((cfg & 0x3Fu) + 1u)) == 0u) {
            fz_now += SC_RX_TIMEOUT_MS + 1u;
            if (i & 1u) {
                sc_rx_tick(&app_state()->link, fz_now); /* the idle poll sees the gap first */
            }
        } else if (cfg & 0x40u) {
            fz_now += 1u;
        }
        /* reference model of the receiver (docs/protocol.md "Receiver") */
        if (mstate != SC_RX_TEXT && (uint32_t)(fz_now - mlast) > SC_RX_TIMEOUT_MS) {
            mstate = SC_RX_TEXT;
        }
        mlast = fz_now;
        app_rx_byte(b, fz_now);
        FZ_ASSERT(app_state()->link.rx_len <= SC_MAX_ENCODED, "receiver length past its buffer");
        FZ_ASSERT(app_state()->link.rx_state <= SC_RX_DISCARD, "receiver state corrupt");
        nf = fz_take_output(frames, FZ_MAX_FRAMES);
        switch (mstate) {
        case SC_RX_TEXT:
            if (b == 0x01u) {
                mstate = SC_RX_FRAME;
                model_buf[0] = b;
                mlen = 1;
            }
            break;
        case SC_RX_FRAME:
            if (b == 0u) {
                expect_reply_to(model_buf, mlen, nf);
                ends = 1;
                mstate = SC_RX_TEXT;
            } else if (mlen >= SC_MAX_ENCODED) {
                mstate = SC_RX_DISCARD;
            } else {
                model_buf[mlen++] = b;
            }
            break;
        default:
            if (b == 0u) {
                FZ_ASSERT(app_state()->text_stream ? nf == 0u
                                                   : (nf == 1u && frames[0].cmd == SC_CMD_ERROR &&
                                                      frames[0].seq == 0u &&
                                                      frames[0].payload[0] == SC_ERR_OVERSIZE),
                          "oversize frame: no OVERSIZE error (or one while the text stream is on)");
                ends = 1;
                mstate = SC_RX_TEXT;
            }
            break;
        }
        if (!ends) {
            FZ_ASSERT(nf == 0u, "a frame was sent although no request ended");
        }
        FZ_ASSERT(app_state()->link.rx_state == mstate,
                  "receiver state differs from the specification");
    }
    /* After any input: 0x00, then a valid PING is answered exactly. */
    for (i = 0; i < size && plen < sizeof ping; i++) {
        ping[plen++] = data[size - 1u - i];
    }
    wn = fz_encode_frame(SC_CMD_PING, 0x5Au, ping, plen, 0, wire);
    fz_now += 1u;
    for (i = 0; i < wn; i++) {
        app_rx_byte(wire[i], fz_now);
    }
    nf = fz_take_output(frames, FZ_MAX_FRAMES);
    FZ_ASSERT(nf >= 1u && nf <= 2u, "final PING: wrong number of replies");
    FZ_ASSERT(fz_same_frame(&frames[nf - 1u], SC_CMD_PING | SC_REPLY_FLAG, 0x5Au, ping, plen),
              "final PING not answered exactly");
    return 0;
}

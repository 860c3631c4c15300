/*
 * POSIX implementation of hal.h for the host build: UART on file
 * descriptors, monotonic clock, simulated I2C bus (sim_bus.c).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <poll.h>
#include <time.h>
#include <unistd.h>

#include "hal.h"
#include "hal_host.h"
#include "sim_bus.h"

static int in_fd = 0, out_fd = 1, at_eof;
static uint8_t rbuf[256];
static size_t rlen, rpos;
static struct timespec t0;
static int t0_set;

void hal_host_set_fds(int in, int out)
{
    in_fd = in;
    out_fd = out;
    rlen = rpos = 0;
    at_eof = 0;
}

int hal_host_eof(void)
{
    return at_eof;
}

int hal_uart_read(uint8_t *byte)
{
    if (rpos == rlen) {
        struct pollfd p;
        ssize_t n;
        if (at_eof) {
            return 0;
        }
        p.fd = in_fd;
        p.events = POLLIN;
        p.revents = 0;
        if (poll(&p, 1, 0) <= 0 || !(p.revents & (POLLIN | POLLHUP | POLLERR))) {
            return 0;
        }
        n = read(in_fd, rbuf, sizeof rbuf);
        if (n == 0) {
            at_eof = 1;
            return 0;
        }
        if (n < 0) {
            if (errno == EIO) {
                /* pty without an open slave: nobody is connected */
                struct timespec ts = {0, 1000000L};
                nanosleep(&ts, NULL);
            }
            return 0;
        }
        rlen = (size_t)n;
        rpos = 0;
    }
    *byte = rbuf[rpos++];
    return 1;
}

void hal_uart_write(const uint8_t *data, size_t len)
{
    while (len > 0u) {
        ssize_t n = write(out_fd, data, len);
        if (n > 0) {
            data += n;
            len -= (size_t)n;
            continue;
        }
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            /* A full pty: wait while a host has the slave open (like a UART whose
             * host reads slowly); drop once nobody is connected (POLLHUP), like a
             * UART with no cable. */
            struct pollfd p;
            p.fd = out_fd;
            p.events = POLLOUT;
            p.revents = 0;
            if (poll(&p, 1, 100) > 0 && (p.revents & (POLLHUP | POLLERR)) &&
                !(p.revents & POLLOUT)) {
                return;
            }
            continue;
        }
        return; /* closed pipe or socket: nobody reads */
    }
}

uint32_t hal_millis(void)
{
    struct timespec t;
    int64_t ns;
    clock_gettime(CLOCK_MONOTONIC, &t);
    if (!t0_set) {
        t0 = t;
        t0_set = 1;
    }
    ns = (int64_t)(t.tv_sec - t0.tv_sec) * 1000000000LL + (int64_t)(t.tv_nsec - t0.tv_nsec);
    return (uint32_t)((uint64_t)ns / 1000000u);
}

void hal_led(int on)
{
    (void)on;
}

void hal_idle(void)
{
    struct pollfd p;
    if (rpos < rlen || at_eof) {
        if (at_eof) {
            struct timespec ts = {0, 1000000L};
            nanosleep(&ts, NULL);
        }
        return;
    }
    p.fd = in_fd;
    p.events = POLLIN;
    p.revents = 0;
    poll(&p, 1, 1);
}

const char *hal_board_name(void)
{
    return "host";
}

uint32_t hal_stack_unused(void)
{
    return 0xFFFFFFFFu; /* the host cannot tell */
}

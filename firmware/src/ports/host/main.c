/*
 * smartcup_host: the firmware's application core on a POSIX host, with the
 * simulated PCA9546A + 4 MPRLS bus (sim_bus.c).
 *
 *   smartcup_host                 UART = stdin/stdout (exits at EOF on stdin)
 *   smartcup_host --pty           UART = a new pty; prints its slave path
 *                                 (e.g. /dev/pts/5) on stdout's first line
 *   smartcup_host --tcp PORT      UART = one TCP client on 127.0.0.1:PORT
 *                                 (0: any free port); prints
 *                                 "socket://127.0.0.1:<port>" on stdout's first line
 *   --conv-ms N                   MPRLS conversion time of the simulated chips
 *   --sim-mux N,P1,P2,P3,P4       the simulated switch: N ports (4 a PCA9546A,
 *                                 8 a PCA9548A), chamber i's MPRLS on port Pi
 */
#define _DEFAULT_SOURCE
#define _XOPEN_SOURCE 600
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include "app.h"
#include "hal.h"
#include "sc_chambers.h"
#include "hal_host.h"
#include "sim_bus.h"

static int open_pty(void)
{
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    struct termios t;
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) {
        perror("smartcup_host: pty");
        exit(2);
    }
    if (tcgetattr(fd, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(fd, TCSANOW, &t);
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    printf("%s\n", ptsname(fd));
    fflush(stdout);
    return fd;
}

static int listen_tcp(int port)
{
    struct sockaddr_in a;
    socklen_t al = sizeof a;
    int one = 1, s = socket(AF_INET, SOCK_STREAM, 0), c;
    if (s < 0) {
        perror("smartcup_host: socket");
        exit(2);
    }
    setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons((uint16_t)port);
    if (bind(s, (struct sockaddr *)&a, sizeof a) != 0 || listen(s, 1) != 0 ||
        getsockname(s, (struct sockaddr *)&a, &al) != 0) {
        perror("smartcup_host: bind");
        exit(2);
    }
    printf("socket://127.0.0.1:%u\n", (unsigned)ntohs(a.sin_port));
    fflush(stdout);
    c = accept(s, NULL, NULL);
    if (c < 0) {
        perror("smartcup_host: accept");
        exit(2);
    }
    setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    close(s);
    return c;
}

int main(int argc, char **argv)
{
    int i, fd = -1;
    signal(SIGPIPE, SIG_IGN);
    sim_bus_reset();
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--pty") == 0) {
            fd = open_pty();
        } else if (strcmp(argv[i], "--tcp") == 0 && i + 1 < argc) {
            fd = listen_tcp(atoi(argv[++i]));
        } else if (strcmp(argv[i], "--conv-ms") == 0 && i + 1 < argc) {
            sim_bus_set_conv_ms((uint32_t)atoi(argv[++i]));
        } else if (strcmp(argv[i], "--sim-mux") == 0 && i + 1 < argc) {
            /* M,P1,...,PN: the switch's ports and the port of each of the N chambers */
            unsigned v[1 + SC_N_CH + 1u];
            uint8_t port[SC_N_CH];
            int k, got = 0, used = 0;
            const char *t = argv[++i];
            while (got < (int)(sizeof v / sizeof v[0]) &&
                   sscanf(t, got ? ",%u%n" : "%u%n", &v[got], &used) == 1) {
                got++;
                t += used;
            }
            if (got != 1 + (int)SC_N_CH || *t != '\0') {
                fprintf(stderr, "smartcup_host: --sim-mux M,P1..P%u (M ports, one port per "
                                "chamber)\n", (unsigned)SC_N_CH);
                return 2;
            }
            for (k = 0; k < (int)SC_N_CH; k++) {
                port[k] = (uint8_t)(v[k + 1] > 255u ? 255u : v[k + 1]);
            }
            if (sim_bus_set_mux((uint8_t)(v[0] > 255u ? 255u : v[0]), port) != 0) {
                fprintf(stderr, "smartcup_host: --sim-mux: 4 or 8 ports, distinct ports below\n");
                return 2;
            }
        } else {
            fprintf(stderr, "usage: %s [--pty | --tcp PORT] [--conv-ms N] [--sim-mux M,P1,..,PN]\n", argv[0]);
            return 2;
        }
    }
    if (fd >= 0) {
        hal_host_set_fds(fd, fd);
    } else {
        hal_host_set_fds(0, 1);
    }
    app_init();
    for (;;) {
        app_poll();
        if (hal_host_eof()) {
            /* end of input (stdin closed, TCP client gone): send the replies still
             * deferred (SAMPLE, TARE: at most ~3 s), then stop */
            uint32_t t0 = hal_millis();
            while (app_busy() && (uint32_t)(hal_millis() - t0) < 5000u) {
                app_poll();
            }
            return 0;
        }
    }
}

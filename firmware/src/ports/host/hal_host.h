#ifndef SMARTCUP_HAL_HOST_H
#define SMARTCUP_HAL_HOST_H
/* POSIX host port: UART on file descriptors (stdio, a pty master or a TCP
 * connection). */
void hal_host_set_fds(int in_fd, int out_fd);
/* 1 once the input reached end of file (stdin closed). */
int hal_host_eof(void);
#endif

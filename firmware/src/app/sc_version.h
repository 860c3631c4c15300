/* Firmware version (INFO bytes 1..3 and the start-up banner). */
#ifndef SMARTCUP_SC_VERSION_H
#define SMARTCUP_SC_VERSION_H

#define SC_FW_VERSION_MAJOR 0
#define SC_FW_VERSION_MINOR 1
#define SC_FW_VERSION_PATCH 0
#define SC_FW_VERSION_STRING "0.1.0"

#endif /* SMARTCUP_SC_VERSION_H */

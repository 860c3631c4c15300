#include <stdio.h>

#include "sc_chambers.h"
#include "test_hal.h"

/* The unit tests run on an image of any chamber count, 3..8 (MODEL_HEADER_DIR: the
 * model header of that cup); their frames and expectations follow SC_N_CH. */

int main(void)
{
    test_cobs_crc();
    test_protocol();
    test_sensors();
    test_app();
    test_cupstate();
    printf("%d checks, %d failures, %u chambers\n", t_checks, t_failures, (unsigned)SC_N_CH);
    return t_failures ? 1 : 0;
}

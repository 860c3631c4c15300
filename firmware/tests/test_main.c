#include <stdio.h>

#include "sc_chambers.h"
#include "test_hal.h"

/* The unit tests' frames and expectations are those of the paper's 4-chamber cup; images
 * of other chamber counts are tested end to end by tests/firmware/test_firmware_n_chambers.py. */
#if SC_MODEL_N_CHAMBERS != 4
#error "the C unit tests are written for the 4-chamber image"
#endif

int main(void)
{
    test_cobs_crc();
    test_protocol();
    test_sensors();
    test_app();
    test_cupstate();
    printf("%d checks, %d failures\n", t_checks, t_failures);
    return t_failures ? 1 : 0;
}

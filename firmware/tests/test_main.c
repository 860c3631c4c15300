#include <stdio.h>

#include "test_hal.h"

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

/* Compiled as C99 with -Wall -Wextra -Wpedantic -Werror: the C headers must stay plain C. */
#include "crane_servo/crane_servo.h"
#include "crane_servo/crane_servo_baselines.h"

size_t crane_servo_c_header_check(void);

size_t crane_servo_c_header_check(void)
{
    cs_config_d config = {0};
    cs_signals_f signals = {0};
    (void)signals;
    return sizeof config + cs_storage_size_f();
}

/*
 * Sizing image: the same startup and HAL as the firmware with a main that only configures,
 * resets and steps the controller (CRANE_SERVO_FW_WITH_CONTROLLER=1), or does the same I/O
 * without a controller (=0). The difference of the two images' sizes is the controller as
 * linked, library helpers (libm, libgcc soft-float / 64-bit division) included.
 */
#include <cstdint>

#include "hal.h"

#if CRANE_SERVO_FW_WITH_CONTROLLER
#include "controller_port.hpp"
#endif

volatile float g_in[3] = {0.05f, 0.25f, 0.0f};
volatile float g_out[2];

int main(int argc, char** argv) {
    hal_init(argc, argv);
#if CRANE_SERVO_FW_WITH_CONTROLLER
    if (fw::configure() != 0) return 2;
    fw::reset(fw::position_from_float(g_in[0]), fw::position_from_float(g_in[1]));
    fw::start_move(fw::position_from_float(0.5f), fw::position_from_float(0.05f), 0u);
    fw::Voltage u[2];
    for (int k = 0; k < 10; ++k) {
        fw::step(fw::position_from_float(g_in[0]), fw::position_from_float(g_in[1]),
                 fw::angle_from_float(g_in[2]), u);
        g_out[0] = fw::to_float(u[0]);
        g_out[1] = fw::to_float(u[1]);
    }
    (void)fw::moving();
    (void)fw::last_step_info();
#else
    for (int k = 0; k < 10; ++k) {
        g_out[0] = g_in[0];
        g_out[1] = g_in[1] + g_in[2];
    }
#endif
    return 0;
}

/*
 * The firmware's view of the controller: one statically allocated
 * crane_servo::ServoController<fw::Scalar>, configured from the generated gains header.
 * Everything the application needs goes through these few functions, compiled in one
 * translation unit (controller_port.cpp) so that the controller can be sized on its own
 * (the crane_servo_ctl library).
 *
 * The scalar of the image is a build option (CMake CRANE_SERVO_SCALAR):
 *   float  -> float (M4F: hardware FPU; M3/M0: soft-float)
 *   double -> double (host builds only, for comparison)
 *   fixed  -> CRANE_SERVO_FW_FIXED_TYPE, default crane_servo::Fixed<16> (needs the
 *             ScalarTraits specialisation of the fixed-point controller)
 */
#ifndef CRANE_SERVO_FW_CONTROLLER_PORT_HPP
#define CRANE_SERVO_FW_CONTROLLER_PORT_HPP

#include <cstdint>

#if defined(CRANE_SERVO_FW_SCALAR_FIXED)
#include "crane_servo/fixed_point.hpp"
#ifndef CRANE_SERVO_FW_FIXED_TYPE
#define CRANE_SERVO_FW_FIXED_TYPE crane_servo::Fixed<16>
#endif
#endif

namespace fw {

#if defined(CRANE_SERVO_FW_SCALAR_FIXED)
using Scalar = CRANE_SERVO_FW_FIXED_TYPE;
constexpr const char* kScalarName = "fixed";
#elif defined(CRANE_SERVO_FW_SCALAR_DOUBLE)
using Scalar = double;
constexpr const char* kScalarName = "double";
#else
using Scalar = float;
constexpr const char* kScalarName = "float";
#endif

/* One step's outcome in the numbering of the C ABI (cs_status, CS_FAULT_*, CS_FLAG_*,
 * cs_phase), as the replay records carry it. */
struct StepInfo {
    std::uint8_t status;
    std::uint8_t faults;
    std::uint8_t flags;
    std::uint8_t phase;
};

/* Configure from crane_servo_gains.h; returns 0 on success, else 1 + ConfigStatus. */
int configure();
/* Human-readable reason for configure()'s refusal. */
const char* configure_message(int code);
/* reset(x0, l0) / start_move: cs_status codes. */
int reset(Scalar x0, Scalar l0);
int start_move(Scalar x_target, Scalar l_target, std::uint32_t hoist_zone);
/* One step; u[2] receives the applied voltages (0 on a fault). Returns cs_status. */
int step(Scalar y_x, Scalar y_l, Scalar y_theta, Scalar u[2]);
bool moving();
StepInfo last_step_info();

/* Conversions at the edges (never inside a timed step). */
Scalar from_float(float v);
float to_float(Scalar v);
/* Encoder counts to metres/radians: axis 0 travel, 1 rope, 2 swing. */
Scalar from_counts(std::int32_t counts, int axis);
/* Sample time in microseconds, from the gains. */
std::uint32_t sample_time_us();

}  // namespace fw

#endif

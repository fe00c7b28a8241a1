/*
 * The statically allocated controller and its configuration from the generated gains header
 * (see README.md "Gains header" for the macros it must define). This translation unit is
 * the whole controller as linked into the image (library crane_servo_ctl).
 */
#include "controller_port.hpp"

#include "crane_servo/servo_controller.hpp"
#include "crane_servo_gains.h"

/* The gains header (crane_servo.codegen, or tools/gen_default_gains.py as a stand-in) defines
 * the configuration as `crane_servo_gains_d` (cs_config_d) and `crane_servo_gains_f`
 * (cs_config_f), plus CRANE_SERVO_GAINS_TS. The firmware converts crane_servo_gains_d to its
 * scalar once at boot (constant-folded for float: double -> float is what the library's own
 * float configuration does, so the image and the library run the same numbers). */
#ifndef CRANE_SERVO_GAINS_TS
#error "crane_servo_gains.h must define CRANE_SERVO_GAINS_TS and crane_servo_gains_d"
#endif

/* Encoder resolutions are optional in the gains header: 4096 counts/rev (DESIGN.md). */
#ifndef CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT
#define CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT (6.283185307179586 * 37.5e-3 / 4096.0)
#endif
#ifndef CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT
#define CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT (6.283185307179586 * 13.5e-3 / 4096.0)
#endif
#ifndef CRANE_SERVO_GAINS_ENCODER_THETA_RAD_PER_COUNT
#define CRANE_SERVO_GAINS_ENCODER_THETA_RAD_PER_COUNT (6.283185307179586 / 4096.0)
#endif

namespace fw {
namespace {

using crane_servo::lit;
using Traits = crane_servo::ScalarTraits<Scalar>;

/* The controller: static storage, no heap. */
crane_servo::ServoController<Scalar> g_controller;

crane_servo::AxisConfig<Scalar> axis_config(const cs_axis_config_d& a) {
    crane_servo::AxisConfig<Scalar> c;
    c.a = lit<Scalar>(a.a);
    c.b = lit<Scalar>(a.b);
    c.bd = lit<Scalar>(a.bd);
    c.k_pos = lit<Scalar>(a.k_pos);
    c.k_vel = lit<Scalar>(a.k_vel);
    c.l_pos = lit<Scalar>(a.l_pos);
    c.l_vel = lit<Scalar>(a.l_vel);
    c.c = lit<Scalar>(a.c);
    c.alpha1 = lit<Scalar>(a.alpha1);
    c.alpha2 = lit<Scalar>(a.alpha2);
    c.u_max = lit<Scalar>(a.u_max);
    c.accel_max = lit<Scalar>(a.accel_max);
    c.speed_max = lit<Scalar>(a.speed_max);
    return c;
}

crane_servo::Config<Scalar> gains_config() {
    const cs_config_d& g = crane_servo_gains_d;
    crane_servo::Config<Scalar> c;
    c.ts = lit<Scalar>(g.ts);
    c.mass = lit<Scalar>(g.mass);
    c.gravity = lit<Scalar>(g.gravity);
    c.k_theta = lit<Scalar>(g.k_theta);
    c.rope_min = lit<Scalar>(g.rope_min);
    c.rope_max = lit<Scalar>(g.rope_max);
    c.swing_limit = lit<Scalar>(g.swing_limit);
    c.n_final = g.n_final;
    c.n_correction = g.n_correction;
    c.enforce_passivity = g.enforce_passivity != 0;
    c.travel = axis_config(g.travel);
    c.hoist = axis_config(g.hoist);
    return c;
}

/* crane_servo::Status -> cs_status (crane_servo.h). */
int to_cs_status(crane_servo::Status s) {
    using crane_servo::Status;
    switch (s) {
    case Status::kOk: return 0;
    case Status::kNotConfigured:
    case Status::kNotReset: return 4;  /* CS_ERR_NOT_READY */
    case Status::kBusy: return 5;      /* CS_ERR_BUSY */
    case Status::kInitialState:
    case Status::kTargetNonFinite:
    case Status::kRopeTarget:
    case Status::kProfileTooLong: return 6; /* CS_ERR_MOVE */
    case Status::kFault: return 7;          /* CS_FAULT */
    }
    return 4;
}

}  // namespace

int configure() {
    const crane_servo::ConfigStatus s = g_controller.configure(gains_config());
    return s == crane_servo::ConfigStatus::kOk ? 0 : 1 + static_cast<int>(s);
}

const char* configure_message(int code) {
    return code == 0 ? "" : crane_servo::message(static_cast<crane_servo::ConfigStatus>(code - 1));
}

int reset(Scalar x0, Scalar l0) { return to_cs_status(g_controller.reset(x0, l0)); }

int start_move(Scalar x_target, Scalar l_target, std::uint32_t hoist_zone) {
    const auto zone = hoist_zone == 1u ? crane_servo::HoistZone::kDecelerating
                                       : crane_servo::HoistZone::kAccelerating;
    return to_cs_status(g_controller.start_move(x_target, l_target, zone));
}

int step(Scalar y_x, Scalar y_l, Scalar y_theta, Scalar u[2]) {
    crane_servo::Axes<Scalar> out;
    const crane_servo::Status s = g_controller.step(y_x, y_l, y_theta, out);
    u[0] = out(0);
    u[1] = out(1);
    return to_cs_status(s);
}

bool moving() { return g_controller.moving(); }

StepInfo last_step_info() {
    const crane_servo::Signals<Scalar>& s = g_controller.signals();
    StepInfo info;
    info.status = g_controller.faulted() ? 7u : 0u;
    info.faults = static_cast<std::uint8_t>(s.faults);
    info.flags = static_cast<std::uint8_t>(s.flags);
    info.phase = static_cast<std::uint8_t>(s.phase);
    return info;
}

Scalar from_float(float v) { return Traits::from_double(static_cast<double>(v)); }

float to_float(Scalar v) { return static_cast<float>(Traits::to_double(v)); }

Scalar from_counts(std::int32_t counts, int axis) {
    static const Scalar kResolution[3] = {lit<Scalar>(CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT),
                                          lit<Scalar>(CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT),
                                          lit<Scalar>(CRANE_SERVO_GAINS_ENCODER_THETA_RAD_PER_COUNT)};
    return Traits::from_count(static_cast<std::uint32_t>(counts < 0 ? -counts : counts)) *
           (counts < 0 ? -kResolution[axis] : kResolution[axis]);
}

std::uint32_t sample_time_us() {
    return static_cast<std::uint32_t>(CRANE_SERVO_GAINS_TS * 1e6 + 0.5);
}

}  // namespace fw

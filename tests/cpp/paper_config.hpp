// Shared fixtures of the C++ tests: the paper's controller configuration (Ts = 0.01 s, gains
// by pole placement, docs/paper_readings.md), the scalar types every typed test runs over, and an
// ideal linear plant.
#ifndef CRANE_SERVO_TESTS_PAPER_CONFIG_HPP
#define CRANE_SERVO_TESTS_PAPER_CONFIG_HPP

#include <cmath>

#include <gtest/gtest.h>

#include "crane_servo/servo.hpp"
#include "paper_design.hpp"

namespace crane_servo_test {

using Scalars = ::testing::Types<double, float>;

// Agreement with an exact value after the paper's trips in S: measured up to 6e-15 (double)
// and 5.4e-6 (float, a position of ~0.5 m through 1400 Euler steps of the reference model);
// bounds ~4-5x that.
template <typename S>
constexpr double tolerance()
{
    return sizeof(S) == sizeof(double) ? 3e-14 : 2e-5;
}

constexpr double kPi = 3.14159265358979323846;

// ZOH model (eqs 9-12), K placing A - B K at {p1, p2}, L placing A - L C at {o1, o2}.
inline crane_servo::AxisConfig<double> design_axis(double j, double b_visc, double k_motor,
                                                   double p1, double p2, double o1, double o2)
{
    return design_axis_as<crane_servo::AxisConfig<double>>(j, b_visc, k_motor, p1, p2, o1, o2);
}

inline crane_servo::Config<double> paper_config_double()
{
    return paper_config_as<crane_servo::Config<double>>(kPi / 2.0);
}

template <typename S>
crane_servo::AxisConfig<S> cast_axis(const crane_servo::AxisConfig<double>& d)
{
    return {S(d.a),      S(d.b),      S(d.bd),     S(d.k_pos),  S(d.k_vel),
            S(d.l_pos),  S(d.l_vel),  S(d.c),      S(d.alpha1), S(d.alpha2),
            S(d.u_max),  S(d.accel_max), S(d.speed_max)};
}

template <typename S>
crane_servo::Config<S> paper_config()
{
    const crane_servo::Config<double> d = paper_config_double();
    crane_servo::Config<S> c;
    c.ts = S(d.ts);
    c.mass = S(d.mass);
    c.gravity = S(d.gravity);
    c.k_theta = S(d.k_theta);
    c.rope_min = S(d.rope_min);
    c.rope_max = S(d.rope_max);
    c.swing_limit = S(d.swing_limit);
    c.n_final = d.n_final;
    c.n_correction = d.n_correction;
    c.enforce_passivity = d.enforce_passivity;
    c.travel = cast_axis<S>(d.travel);
    c.hoist = cast_axis<S>(d.hoist);
    return c;
}

// The controller's own model, x(k+1) = A x + B u - bd f_d per axis, driven by a disturbance the
// test chooses. With f_d equal to the controller's computed disturbance it is the ideal plant.
template <typename S>
struct LinearPlant {
    crane_servo::Config<S> config;
    crane_servo::AxesState<S> state;

    LinearPlant(const crane_servo::Config<S>& c, S x0, S l0) : config(c)
    {
        state.position << x0, l0;
        state.velocity.setZero();
    }

    void update(const crane_servo::Axes<S>& u, const crane_servo::Axes<S>& fd)
    {
        const crane_servo::Axes<S> a(config.travel.a, config.hoist.a);
        const crane_servo::Axes<S> b(config.travel.b, config.hoist.b);
        const crane_servo::Axes<S> bd(config.travel.bd, config.hoist.bd);
        state.position = state.position + config.ts * state.velocity;
        state.velocity = a * state.velocity + b * u - bd * fd;
    }
};

}  // namespace crane_servo_test

#endif  // CRANE_SERVO_TESTS_PAPER_CONFIG_HPP

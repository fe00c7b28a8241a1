// The paper's configuration for the tests, written once for any configuration struct with the
// fields of cs_config_d / crane_servo::Config<double> (the C ABI's and the C++ controller's).
// No gtest here: the fuzz targets (tests/fuzz) use it too.
#ifndef CRANE_SERVO_TEST_PAPER_DESIGN_HPP
#define CRANE_SERVO_TEST_PAPER_DESIGN_HPP

#include <cmath>

namespace crane_servo_test {

constexpr double kTs = 0.01;

// ZOH model (eqs 9-12), K placing A - B K at {p1, p2}, L placing A - L C at {o1, o2}.
template <typename Axis>
Axis design_axis_as(double j, double b_visc, double k_motor, double p1, double p2, double o1,
                    double o2)
{
    Axis c{};
    c.a = std::exp(-b_visc * kTs / j);
    c.b = k_motor * (1.0 - c.a) / b_visc;
    c.bd = (1.0 - c.a) / b_visc;
    c.k_vel = (1.0 + c.a - (p1 + p2)) / c.b;
    c.k_pos = (p1 * p2 - c.a + c.b * c.k_vel) / (kTs * c.b);
    c.l_pos = 1.0 + c.a - (o1 + o2);
    c.l_vel = (o1 * o2 - (1.0 - c.l_pos) * c.a) / kTs;
    c.u_max = 24.0;
    return c;
}

// Tables I and III, the paper's poles, k_theta = 0.2; the swing limit is the caller's.
template <typename Config>
Config paper_config_as(double swing_limit)
{
    Config c{};
    c.ts = kTs;
    c.mass = 0.8;
    c.gravity = 9.81;
    c.k_theta = 0.2;
    c.rope_min = 0.02;
    c.rope_max = 0.6;
    c.swing_limit = swing_limit;
    c.n_final = 900U;
    c.n_correction = 500U;
    c.enforce_passivity = true;

    using Axis = decltype(c.travel);
    c.travel = design_axis_as<Axis>(75e-4, 0.0963, 14e-4, 0.62, 0.88, 0.3, 0.35);
    c.travel.c = 13e-3 * 37.5e-3;
    c.travel.alpha1 = 23e-4;
    c.travel.alpha2 = 21e-4;
    c.travel.accel_max = 0.0225;
    c.travel.speed_max = 0.09;

    c.hoist = design_axis_as<Axis>(66e-4, 24.55e-2, 14e-4, 0.73, 0.74, 0.3, 0.35);
    c.hoist.c = 13e-3 * 13.5e-3;
    c.hoist.alpha1 = 13e-4;
    c.hoist.alpha2 = 14e-4;
    c.hoist.accel_max = 0.05;
    c.hoist.speed_max = 0.1;
    return c;
}

}  // namespace crane_servo_test

#endif

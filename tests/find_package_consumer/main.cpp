// Runs a few steps through the installed C++ headers and the installed C ABI, and checks that
// both give the same voltages.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "crane_servo/crane_servo.h"
#include "crane_servo/servo.hpp"

namespace {

cs_axis_config_d axis(double j, double b_visc, double p1, double p2)
{
    const double ts = 0.01;
    cs_axis_config_d c{};
    c.a = std::exp(-b_visc * ts / j);
    c.b = 14e-4 * (1.0 - c.a) / b_visc;
    c.bd = (1.0 - c.a) / b_visc;
    c.k_vel = (1.0 + c.a - (p1 + p2)) / c.b;
    c.k_pos = (p1 * p2 - c.a + c.b * c.k_vel) / (ts * c.b);
    c.l_pos = 1.0 + c.a - 0.65;
    c.l_vel = (0.105 - (1.0 - c.l_pos) * c.a) / ts;
    c.c = 13e-3 * 37.5e-3;
    c.u_max = 24.0;
    c.accel_max = 0.05;
    c.speed_max = 0.1;
    return c;
}

crane_servo::AxisConfig<double> to_cpp(const cs_axis_config_d& c)
{
    return {c.a, c.b, c.bd, c.k_pos, c.k_vel, c.l_pos, c.l_vel,
            c.c, c.alpha1, c.alpha2, c.u_max, c.accel_max, c.speed_max};
}

}  // namespace

int main()
{
    cs_config_d config{};
    config.ts = 0.01;
    config.mass = 0.8;
    config.gravity = 9.81;
    config.k_theta = 0.2;
    config.rope_min = 0.02;
    config.rope_max = 0.6;
    config.swing_limit = 1.5;
    config.n_final = 900U;
    config.n_correction = 500U;
    config.enforce_passivity = 1;
    config.travel = axis(75e-4, 0.0963, 0.62, 0.88);
    config.hoist = axis(66e-4, 0.2455, 0.73, 0.74);

    std::vector<unsigned char> storage(cs_storage_size_d() + cs_storage_align());
    void* aligned = storage.data();
    while (reinterpret_cast<std::uintptr_t>(aligned) % cs_storage_align() != 0U) {
        aligned = static_cast<unsigned char*>(aligned) + 1;
    }
    cs_controller_d* ctl = nullptr;
    if (cs_init_d(aligned, cs_storage_size_d(), &config, &ctl) != CS_OK ||
        cs_reset_d(ctl, 0.05, 0.25) != CS_OK ||
        cs_start_move_d(ctl, 0.5, 0.05, CS_HOIST_ACCELERATING) != CS_OK) {
        std::printf("C ABI refused: %s\n", cs_last_error());
        return 1;
    }

    crane_servo::Config<double> cpp;
    cpp.ts = config.ts;
    cpp.mass = config.mass;
    cpp.gravity = config.gravity;
    cpp.k_theta = config.k_theta;
    cpp.rope_min = config.rope_min;
    cpp.rope_max = config.rope_max;
    cpp.swing_limit = config.swing_limit;
    cpp.n_final = config.n_final;
    cpp.n_correction = config.n_correction;
    cpp.enforce_passivity = true;
    cpp.travel = to_cpp(config.travel);
    cpp.hoist = to_cpp(config.hoist);
    crane_servo::ServoController<double> controller;
    if (controller.configure(cpp) != crane_servo::ConfigStatus::kOk ||
        controller.reset(0.05, 0.25) != crane_servo::Status::kOk ||
        controller.start_move(0.5, 0.05, crane_servo::HoistZone::kAccelerating) !=
            crane_servo::Status::kOk) {
        std::printf("C++ controller refused the configuration\n");
        return 1;
    }

    for (int k = 0; k < 20; ++k) {
        double u[2];
        crane_servo::Axes<double> u_cpp;
        const double theta = 0.01 * std::sin(0.3 * k);
        if (cs_step_d(ctl, 0.05, 0.25, theta, u) != CS_OK ||
            controller.step(0.05, 0.25, theta, u_cpp) != crane_servo::Status::kOk ||
            u[0] != u_cpp(0) || u[1] != u_cpp(1)) {
            std::printf("step %d disagrees: %s\n", k, cs_last_error());
            return 1;
        }
        std::printf("step %2d  u = (%+.6f, %+.6f) V\n", k, u[0], u[1]);
    }
    std::printf("crane_servo %s: C ABI and C++ agree\n", cs_version());
    return 0;
}

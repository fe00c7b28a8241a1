// The C ABI's configuration structs (crane_servo.h) as the C++ Config<S>, field for field.
// One constexpr copy shared by the C ABI shim and by firmware that configures the C++
// controller straight from a generated gains header (crane_servo_gains.h), so the mapping of
// fields is written once.
#ifndef CRANE_SERVO_C_CONFIG_HPP
#define CRANE_SERVO_C_CONFIG_HPP

#include "crane_servo/config.hpp"
#include "crane_servo/crane_servo.h"

namespace crane_servo {
namespace detail {

template <typename S, typename CAxis>
constexpr AxisConfig<S> axis_from_c(const CAxis& c)
{
    return {c.a, c.b,      c.bd,     c.k_pos, c.k_vel,     c.l_pos,    c.l_vel,
            c.c, c.alpha1, c.alpha2, c.u_max, c.accel_max, c.speed_max};
}

template <typename S, typename CConfig>
constexpr Config<S> config_from_c(const CConfig& c)
{
    Config<S> out{};
    out.ts = c.ts;
    out.mass = c.mass;
    out.gravity = c.gravity;
    out.k_theta = c.k_theta;
    out.rope_min = c.rope_min;
    out.rope_max = c.rope_max;
    out.swing_limit = c.swing_limit;
    out.n_final = c.n_final;
    out.n_correction = c.n_correction;
    // The C ABI refuses values other than 0 and 1 before it converts.
    out.enforce_passivity = c.enforce_passivity != 0;
    out.travel = axis_from_c<S>(c.travel);
    out.hoist = axis_from_c<S>(c.hoist);
    // Values other than 0 and 1 map to an invalid mode, which validate() refuses.
    out.correction = c.correction == 0 ? CorrectionMode::kPaper
                     : c.correction == 1 ? CorrectionMode::kSmooth
                                         : static_cast<CorrectionMode>(0xFF);
    out.mode = c.mode == 0 ? ControllerMode::kPaper
               : c.mode == 1 ? ControllerMode::kEnhanced
                             : static_cast<ControllerMode>(0xFF);
    const auto& e = c.enhanced;
    out.enhanced = {e.obs_theta,    e.obs_omega,    e.k_angle,      e.k_rate,
                    e.k_excursion,  e.k_excursion_rate, e.travel_l_pos, e.travel_l_vel,
                    e.travel_l_dist, e.hoist_l_pos, e.hoist_l_vel,  e.hoist_l_dist,
                    e.dist_max};
    return out;
}

}  // namespace detail

constexpr Config<double> from_c(const cs_config_d& c) { return detail::config_from_c<double>(c); }
constexpr Config<float> from_c(const cs_config_f& c) { return detail::config_from_c<float>(c); }

}  // namespace crane_servo

#endif  // CRANE_SERVO_C_CONFIG_HPP

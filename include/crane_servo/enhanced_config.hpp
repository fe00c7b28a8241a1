// Configuration of the enhanced mode (docs/enhanced_mode.md): which servo law runs, and the
// gains of the enhanced one (mirrors cs_enhanced_d / cs_enhanced_f of crane_servo.h). All zero,
// and unused, in the paper's mode.
#ifndef CRANE_SERVO_ENHANCED_CONFIG_HPP
#define CRANE_SERVO_ENHANCED_CONFIG_HPP

#include <cstdint>

#include "crane_servo/numerics.hpp"

namespace crane_servo {

// Values equal CS_MODE_* of crane_servo.h.
enum class ControllerMode : std::uint8_t {
    kPaper = 0,     // the paper's servo law, bit for bit
    kEnhanced = 1,  // swing observer + regulator through t_p, disturbance states (IEEE only)
};

// In the configuration-time arithmetic of S (float, double; double for fixed point, which
// refuses the enhanced mode).
template <typename S>
struct EnhancedConfig {
    using R = typename Numerics<S>::Real;
    R obs_theta{};         // swing observer gain on the angle innovation, angle row
    R obs_omega{};         // ... rate row [1/s]
    R k_angle{};           // swing regulator [m/s^2 per rad] (about the quasi-static angle)
    R k_rate{};            // [m/s]
    R k_excursion{};       // pull of the reference back to the plan [1/s^2]
    R k_excursion_rate{};  // [1/s]
    R travel_l_pos{};      // augmented (3-state) travel observer: position row
    R travel_l_vel{};      // velocity row [1/s]
    R travel_l_dist{};     // disturbance row [force units per m]
    R hoist_l_pos{};
    R hoist_l_vel{};
    R hoist_l_dist{};
    R dist_max{};          // bound on each disturbance estimate [force units]
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_ENHANCED_CONFIG_HPP

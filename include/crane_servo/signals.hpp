// Trace of one controller step: the states as the step used them and everything it computed,
// kept until the next step (docs/algorithm.md, last paragraph). Bit values equal the
// CS_FAULT_* / CS_FLAG_* constants of crane_servo.h.
#ifndef CRANE_SERVO_SIGNALS_HPP
#define CRANE_SERVO_SIGNALS_HPP

#include <cstdint>

#include <Eigen/Core>

#include "crane_servo/axes.hpp"
#include "crane_servo/move_sequencer.hpp"

namespace crane_servo {

// Why the controller is in its safe state.
namespace fault {
constexpr std::uint32_t kNonFinite = 1U;    // a measurement (or the voltage) was not finite
constexpr std::uint32_t kRopeLength = 2U;   // rope length <= 0 or outside [rope_min, rope_max]
constexpr std::uint32_t kSwingAngle = 4U;   // |theta| >= swing_limit (theorem condition i)
constexpr std::uint32_t kLatched = 8U;      // an earlier step faulted; reset to clear
}  // namespace fault

// Information about the step, not faults.
namespace flag {
constexpr std::uint32_t kSaturatedTravel = 1U;
constexpr std::uint32_t kSaturatedHoist = 2U;
constexpr std::uint32_t kMoving = 4U;
constexpr std::uint32_t kSwingDamping = 8U;
constexpr std::uint32_t kCorrection = 16U;
}  // namespace flag

template <typename S>
struct Signals {
    std::uint32_t sample{0U};  // index j within the move
    Phase phase{Phase::kIdle};
    std::uint32_t faults{0U};
    std::uint32_t flags{0U};
    Eigen::Array<S, 3, 1> y{Eigen::Array<S, 3, 1>::Zero()};  // x, l, theta
    S dtheta{};
    Axes<S> a_r{Axes<S>::Zero()};     // trajectory accelerations
    Axes<S> u_c{Axes<S>::Zero()};     // command accelerations
    AxesState<S> reference{};         // x_rm after the t_p correction of this sample
    AxesState<S> estimate{};          // x_hat
    Axes<S> fd_hat{Axes<S>::Zero()};  // computed disturbance
    Axes<S> u_ff{Axes<S>::Zero()};
    Axes<S> u_fb{Axes<S>::Zero()};
    Axes<S> u_raw{Axes<S>::Zero()};   // u_ff + u_fb before saturation
    Axes<S> u{Axes<S>::Zero()};       // applied voltage
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_SIGNALS_HPP

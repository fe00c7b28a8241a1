// One value per axis, travel (x) first and hoist (l) second. The controller keeps its states
// "state-major" (all positions in one pair, all velocities in another) so that every equation
// of docs/algorithm.md is one coefficient-wise operation over both axes.
#ifndef CRANE_SERVO_AXES_HPP
#define CRANE_SERVO_AXES_HPP

#include <Eigen/Core>

#include "crane_servo/numerics.hpp"

namespace crane_servo {

template <typename S>
using Axes = Eigen::Array<S, 2, 1>;

constexpr int kTravel = 0;
constexpr int kHoist = 1;

// Position and velocity of both axes, e.g. the reference model or the estimate (the quantity
// types of Numerics<S>; both S for double and float).
template <typename S>
struct AxesState {
    using Position = typename Numerics<S>::Position;
    using Velocity = typename Numerics<S>::Velocity;
    Axes<Position> position{Axes<Position>::Zero()};
    Axes<Velocity> velocity{Axes<Velocity>::Zero()};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_AXES_HPP

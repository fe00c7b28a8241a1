// Predictor-form observer (eq 16), one 2-state block per axis:
//   x_hat(k+1) = A x_hat(k) + B u(k) + W_d f_d_hat(k) + L (y(k) - C x_hat(k)),
// with A = [[1, Ts], [0, a]], B = [0, b]^T, W_d = [0, -bd]^T, C = [1, 0]. It is fed the
// *applied* (saturated) voltage, so saturation does not corrupt the estimate.
#ifndef CRANE_SERVO_OBSERVER_HPP
#define CRANE_SERVO_OBSERVER_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/numerics.hpp"

namespace crane_servo {

template <typename S>
class Observer {
    using N = Numerics<S>;
    using Position = typename N::Position;
    using Velocity = typename N::Velocity;
    using Voltage = typename N::Voltage;
    using Force = typename N::Force;
    using Time = typename N::Time;

public:
    struct Gains {
        Axes<typename N::ModelA> a{Axes<typename N::ModelA>::Zero()};    // velocity pole
        Axes<typename N::ModelB> b{Axes<typename N::ModelB>::Zero()};    // voltage input
        Axes<typename N::ModelBd> bd{Axes<typename N::ModelBd>::Zero()}; // disturbance input
        Axes<typename N::ObserverPos> l_pos{Axes<typename N::ObserverPos>::Zero()};  // position row
        Axes<typename N::ObserverVel> l_vel{Axes<typename N::ObserverVel>::Zero()};  // velocity row
    };

    void configure(const Gains& gains, Time ts)
    {
        gains_ = gains;
        ts_ = ts;
    }

    void reset(const Axes<Position>& position)
    {
        state_.position = position;
        state_.velocity = Axes<Velocity>::Zero();
    }

    // One predictor step from the measured positions y, applied voltage u and computed
    // disturbance fd. The structural zeros of A, B, W_d and C are not multiplied.
    void update(const Axes<Position>& y, const Axes<Voltage>& u, const Axes<Force>& fd)
    {
        const Axes<Position> e = y - state_.position;
        state_.position = state_.position + num::mul<Position>(ts_, state_.velocity) +
                          num::mul<Position>(gains_.l_pos, e);
        state_.velocity = num::mul<Velocity>(gains_.a, state_.velocity) +
                          num::mul<Velocity>(gains_.b, u) - num::mul<Velocity>(gains_.bd, fd) +
                          num::mul<Velocity>(gains_.l_vel, e);
    }

    const AxesState<S>& state() const { return state_; }

private:
    Gains gains_{};
    Time ts_{};
    AxesState<S> state_{};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_OBSERVER_HPP

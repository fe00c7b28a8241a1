// Predictor-form observer (eq 16), one 2-state block per axis:
//   x_hat(k+1) = A x_hat(k) + B u(k) + W_d f_d_hat(k) + L (y(k) - C x_hat(k)),
// with A = [[1, Ts], [0, a]], B = [0, b]^T, W_d = [0, -bd]^T, C = [1, 0]. It is fed the
// *applied* (saturated) voltage, so saturation does not corrupt the estimate.
#ifndef CRANE_SERVO_OBSERVER_HPP
#define CRANE_SERVO_OBSERVER_HPP

#include "crane_servo/axes.hpp"

namespace crane_servo {

template <typename S>
class Observer {
public:
    struct Gains {
        Axes<S> a{Axes<S>::Zero()};      // velocity pole of the model
        Axes<S> b{Axes<S>::Zero()};      // voltage input
        Axes<S> bd{Axes<S>::Zero()};     // disturbance input
        Axes<S> l_pos{Axes<S>::Zero()};  // observer gain, position row
        Axes<S> l_vel{Axes<S>::Zero()};  // observer gain, velocity row
    };

    void configure(const Gains& gains, S ts)
    {
        gains_ = gains;
        ts_ = ts;
    }

    void reset(const Axes<S>& position)
    {
        state_.position = position;
        state_.velocity = Axes<S>::Zero();
    }

    // One predictor step from the measured positions y, applied voltage u and computed
    // disturbance fd. The structural zeros of A, B, W_d and C are not multiplied.
    void update(const Axes<S>& y, const Axes<S>& u, const Axes<S>& fd)
    {
        const Axes<S> e = y - state_.position;
        state_.position = state_.position + ts_ * state_.velocity + gains_.l_pos * e;
        state_.velocity =
            gains_.a * state_.velocity + gains_.b * u - gains_.bd * fd + gains_.l_vel * e;
    }

    const AxesState<S>& state() const { return state_; }

private:
    Gains gains_{};
    S ts_{};
    AxesState<S> state_{};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_OBSERVER_HPP

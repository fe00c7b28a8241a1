// State feedback on the tracking error (eq 13), K = BlockDiag(K_x, K_l):
//   u_fb = K (x_rm - x_hat) = k_pos (p_rm - p_hat) + k_vel (v_rm - v_hat) per axis.
#ifndef CRANE_SERVO_STATE_FEEDBACK_HPP
#define CRANE_SERVO_STATE_FEEDBACK_HPP

#include "crane_servo/axes.hpp"

namespace crane_servo {

template <typename S>
class StateFeedback {
public:
    void configure(const Axes<S>& k_pos, const Axes<S>& k_vel)
    {
        k_pos_ = k_pos;
        k_vel_ = k_vel;
    }

    Axes<S> update(const AxesState<S>& reference, const AxesState<S>& estimate) const
    {
        return k_pos_ * (reference.position - estimate.position) +
               k_vel_ * (reference.velocity - estimate.velocity);
    }

private:
    Axes<S> k_pos_{Axes<S>::Zero()};
    Axes<S> k_vel_{Axes<S>::Zero()};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_STATE_FEEDBACK_HPP

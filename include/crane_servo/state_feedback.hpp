// State feedback on the tracking error (eq 13), K = BlockDiag(K_x, K_l):
//   u_fb = K (x_rm - x_hat) = k_pos (p_rm - p_hat) + k_vel (v_rm - v_hat) per axis.
#ifndef CRANE_SERVO_STATE_FEEDBACK_HPP
#define CRANE_SERVO_STATE_FEEDBACK_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/numerics.hpp"

namespace crane_servo {

template <typename S>
class StateFeedback {
    using N = Numerics<S>;
    using GainPos = typename N::GainPos;
    using GainVel = typename N::GainVel;
    using Voltage = typename N::Voltage;

public:
    void configure(const Axes<GainPos>& k_pos, const Axes<GainVel>& k_vel)
    {
        k_pos_ = k_pos;
        k_vel_ = k_vel;
    }

    Axes<Voltage> update(const AxesState<S>& reference, const AxesState<S>& estimate) const
    {
        return num::mul<Voltage>(k_pos_, reference.position - estimate.position) +
               num::mul<Voltage>(k_vel_, reference.velocity - estimate.velocity);
    }

private:
    Axes<GainPos> k_pos_{Axes<GainPos>::Zero()};
    Axes<GainVel> k_vel_{Axes<GainVel>::Zero()};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_STATE_FEEDBACK_HPP

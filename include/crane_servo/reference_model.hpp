// Reference model (eqs 14-15): one forward-Euler double integrator per axis, driven by the
// command accelerations u_c. Its state is the trajectory the servo tracks.
#ifndef CRANE_SERVO_REFERENCE_MODEL_HPP
#define CRANE_SERVO_REFERENCE_MODEL_HPP

#include "crane_servo/axes.hpp"

namespace crane_servo {

template <typename S>
class ReferenceModel {
public:
    void configure(S ts) { ts_ = ts; }

    void reset(const Axes<S>& position)
    {
        state_.position = position;
        state_.velocity = Axes<S>::Zero();
    }

    // x_rm(k+1) = A_m x_rm(k) + B_m u_c(k), A_m = [[1, Ts], [0, 1]], B_m = [0, Ts]^T.
    void update(const Axes<S>& u_c)
    {
        state_.position = state_.position + ts_ * state_.velocity;
        state_.velocity = state_.velocity + ts_ * u_c;
    }

    // Overwrites the state; used for the t_p correction (Steps 2-3 of Section IV-A).
    void set_state(const AxesState<S>& state) { state_ = state; }

    const AxesState<S>& state() const { return state_; }

private:
    S ts_{};
    AxesState<S> state_{};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_REFERENCE_MODEL_HPP

// Swing damping (theorem condition iv): u_cx = a_xr + k_theta dtheta / cos(theta), which makes
// the swing dynamics output strictly passive when k_theta >= 1.5 |v_l|max. dtheta is the
// backward difference of the measured angle; it is 0 on the first step after a reset because
// the previous angle is unknown.
#ifndef CRANE_SERVO_SWING_DAMPING_HPP
#define CRANE_SERVO_SWING_DAMPING_HPP

#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class SwingDamping {
public:
    void configure(S k_theta, S ts)
    {
        k_theta_ = k_theta;
        ts_ = ts;
    }

    void reset() { has_previous_ = false; }

    // Backward-difference swing rate for the angle measured now.
    S rate(S theta) const
    {
        return has_previous_ ? (theta - theta_previous_) / ts_ : lit<S>(0.0);
    }

    // Travel command acceleration while damping is active.
    S command(S a_xr, S rate, S cos_theta) const { return a_xr + k_theta_ * rate / cos_theta; }

    // Remembers the angle for the next step's backward difference.
    void update(S theta)
    {
        theta_previous_ = theta;
        has_previous_ = true;
    }

private:
    S k_theta_{};
    S ts_{};
    S theta_previous_{};
    bool has_previous_{false};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_SWING_DAMPING_HPP

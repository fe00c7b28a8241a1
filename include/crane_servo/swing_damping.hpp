// Swing damping (theorem condition iv): u_cx = a_xr + k_theta dtheta / cos(theta), which makes
// the swing dynamics output strictly passive when k_theta >= 1.5 |v_l|max. dtheta is the
// backward difference of the measured angle; it is 0 on the first step after a reset because
// the previous angle is unknown.
#ifndef CRANE_SERVO_SWING_DAMPING_HPP
#define CRANE_SERVO_SWING_DAMPING_HPP

#include "crane_servo/numerics.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class SwingDamping {
    using N = Numerics<S>;
    using Angle = typename N::Angle;
    using AngleRate = typename N::AngleRate;
    using Acceleration = typename N::Acceleration;
    using Trig = typename N::Trig;
    using Time = typename N::Time;
    using InvTime = typename N::InvTime;
    using KTheta = typename N::KTheta;

public:
    void configure(KTheta k_theta, Time ts)
    {
        configure(k_theta, ts, num::from_real<InvTime>(typename N::Real(1) / num::to_real(ts)));
    }

    // With 1/Ts already derived (DerivedCoefficients::inv_ts).
    void configure(KTheta k_theta, Time ts, InvTime inv_ts)
    {
        k_theta_ = k_theta;
        ts_ = ts;
        inv_ts_ = inv_ts;
    }

    void reset() { has_previous_ = false; }

    // Backward-difference swing rate for the angle measured now (fixed point: times 1/Ts).
    AngleRate rate(Angle theta) const
    {
        return has_previous_
                   ? AngleRate(num::div_by<AngleRate>(Angle(theta - theta_previous_), ts_, inv_ts_))
                   : num::zero<AngleRate>();
    }

    // Travel command acceleration while damping is active.
    Acceleration command(Acceleration a_xr, AngleRate rate, Trig cos_theta) const
    {
        return a_xr + num::div<Acceleration>(num::mul<Acceleration>(k_theta_, rate), cos_theta);
    }

    // Remembers the angle for the next step's backward difference.
    void update(Angle theta)
    {
        theta_previous_ = theta;
        has_previous_ = true;
    }

private:
    KTheta k_theta_{};
    Time ts_{};
    InvTime inv_ts_{};
    Angle theta_previous_{};
    bool has_previous_{false};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_SWING_DAMPING_HPP

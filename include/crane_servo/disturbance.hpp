// Computed disturbance f_d_hat (eqs 4, 5, 17): the crane forces of the swinging load seen by
// each axis, evaluated with the command accelerations in place of x'' and l'', the measured
// rope length and swing angle, the backward-difference swing rate, and Coulomb friction whose
// sign comes from the reference velocity (docs/algorithm.md step 4).
#ifndef CRANE_SERVO_DISTURBANCE_HPP
#define CRANE_SERVO_DISTURBANCE_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class ComputedDisturbance {
public:
    struct Parameters {
        Axes<S> c{Axes<S>::Zero()};       // r_g R_p per axis
        Axes<S> alpha1{Axes<S>::Zero()};  // friction, positive motion
        Axes<S> alpha2{Axes<S>::Zero()};  // friction, negative motion
        S mass{};
        S gravity{};
    };

    // Swing measurement of one step, shared by both axes.
    struct Swing {
        S rope;      // measured rope length y_l
        S sin;       // sin(y_theta)
        S cos;       // cos(y_theta)
        S rate;      // dtheta
    };

    void configure(const Parameters& p)
    {
        cm_ = p.c * p.mass;
        alpha1_ = p.alpha1;
        alpha2_ = p.alpha2;
        gravity_ = p.gravity;
    }

    // u_c: command accelerations; v_ref: reference velocity at the end of the sample.
    Axes<S> update(const Axes<S>& u_c, const Swing& w, const Axes<S>& v_ref) const
    {
        const S u_cx = u_c(kTravel);
        const S u_cl = u_c(kHoist);
        const S rate2 = w.rate * w.rate;
        Axes<S> fd;
        fd(kTravel) = cm_(kTravel) * (w.sin * w.sin * u_cx + w.sin * u_cl -
                                      w.rope * w.sin * rate2 - gravity_ * w.cos * w.sin) +
                      coulomb(v_ref(kTravel), kTravel);
        fd(kHoist) = cm_(kHoist) * (u_cl + w.sin * u_cx - w.rope * rate2 - gravity_ * w.cos) +
                     coulomb(v_ref(kHoist), kHoist);
        return fd;
    }

    // Reference speeds up to this count as rest [m/s]: Euler rounding leaves ~1e-17 where
    // exact arithmetic gives 0, and a sign picked by rounding would switch ~1.5 V of
    // feedforward (docs/algorithm.md step 4).
    static constexpr double kRestSpeed = 1e-6;

    // Coulomb friction (eq 17): alpha1 moving forward, -alpha2 backward, 0 at rest.
    S coulomb(S v, int axis) const
    {
        const S rest = lit<S>(kRestSpeed);
        if (v > rest) return alpha1_(axis);
        if (v < -rest) return -alpha2_(axis);
        return lit<S>(0.0);
    }

private:
    Axes<S> cm_{Axes<S>::Zero()};  // c m, precomputed
    Axes<S> alpha1_{Axes<S>::Zero()};
    Axes<S> alpha2_{Axes<S>::Zero()};
    S gravity_{};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_DISTURBANCE_HPP

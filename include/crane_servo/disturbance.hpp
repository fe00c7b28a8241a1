// Computed disturbance f_d_hat (eqs 4, 5, 17): the crane forces of the swinging load seen by
// each axis, evaluated with the command accelerations in place of x'' and l'', the measured
// rope length and swing angle, the backward-difference swing rate, and Coulomb friction whose
// sign comes from the reference velocity (docs/algorithm.md step 4).
#ifndef CRANE_SERVO_DISTURBANCE_HPP
#define CRANE_SERVO_DISTURBANCE_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/numerics.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class ComputedDisturbance {
    using N = Numerics<S>;
    using R = typename N::Real;
    using Position = typename N::Position;
    using Velocity = typename N::Velocity;
    using Acceleration = typename N::Acceleration;
    using AngleRate = typename N::AngleRate;
    using AngleRate2 = typename N::AngleRate2;
    using Trig = typename N::Trig;
    using SpecificForce = typename N::SpecificForce;
    using Force = typename N::Force;
    using MassC = typename N::MassC;

public:
    struct Parameters {
        Axes<typename N::ForceScale> c{Axes<typename N::ForceScale>::Zero()};  // r_g R_p
        Axes<Force> alpha1{Axes<Force>::Zero()};  // friction, positive motion
        Axes<Force> alpha2{Axes<Force>::Zero()};  // friction, negative motion
        typename N::Mass mass{};
        SpecificForce gravity{};
    };

    // Swing measurement of one step, shared by both axes.
    struct Swing {
        Position rope;    // measured rope length y_l
        Trig sin;         // sin(y_theta)
        Trig cos;         // cos(y_theta)
        AngleRate rate;   // dtheta
    };

    void configure(const Parameters& p)
    {
        configure(p, num::from_real<MassC>(Axes<R>(num::to_real(p.c) * num::to_real(p.mass))));
    }

    // With c m already derived (DerivedCoefficients::cm).
    void configure(const Parameters& p, const Axes<MassC>& cm)
    {
        cm_ = cm;
        alpha1_ = p.alpha1;
        alpha2_ = p.alpha2;
        gravity_ = p.gravity;
    }

    // u_c: command accelerations; v_ref: reference velocity at the end of the sample.
    Axes<Force> update(const Axes<Acceleration>& u_c, const Swing& w,
                       const Axes<Velocity>& v_ref) const
    {
        const Acceleration u_cx = u_c(kTravel);
        const Acceleration u_cl = u_c(kHoist);
        const AngleRate2 rate2 = num::mul<AngleRate2>(w.rate, w.rate);
        // The terms shared by both axes (each rounded once to SpecificForce).
        const SpecificForce s_ucx = num::mul<SpecificForce>(w.sin, u_cx);
        const SpecificForce s_ucl = num::mul<SpecificForce>(w.sin, u_cl);
        const SpecificForce g_cos = num::mul<SpecificForce>(gravity_, w.cos);
        Axes<Force> fd;
        fd(kTravel) =
            num::mul<Force>(cm_(kTravel),
                            SpecificForce(num::mul<SpecificForce>(num::mul<Trig>(w.sin, w.sin), u_cx) +
                                          s_ucl -
                                          num::mul<SpecificForce>(num::mul<Position>(w.rope, w.sin), rate2) -
                                          num::mul<SpecificForce>(g_cos, w.sin))) +
            coulomb(v_ref(kTravel), kTravel);
        fd(kHoist) =
            num::mul<Force>(cm_(kHoist),
                            SpecificForce(num::cast<SpecificForce>(u_cl) + s_ucx - num::mul<SpecificForce>(w.rope, rate2) - g_cos)) +
            coulomb(v_ref(kHoist), kHoist);
        return fd;
    }

    // Reference speeds up to this count as rest [m/s]: Euler rounding leaves ~1e-17 where
    // exact arithmetic gives 0, and a sign picked by rounding would switch ~1.5 V of
    // feedforward (docs/algorithm.md step 4).
    static constexpr double kRestSpeed = 1e-6;

    // Coulomb friction (eq 17): alpha1 moving forward, -alpha2 backward, 0 at rest.
    Force coulomb(Velocity v, int axis) const
    {
        const Velocity rest = num::constant<Velocity>(kRestSpeed);
        if (v > rest) return alpha1_(axis);
        if (v < -rest) return -alpha2_(axis);
        return num::zero<Force>();
    }

private:
    Axes<MassC> cm_{Axes<MassC>::Zero()};  // c m, precomputed
    Axes<Force> alpha1_{Axes<Force>::Zero()};
    Axes<Force> alpha2_{Axes<Force>::Zero()};
    SpecificForce gravity_{};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_DISTURBANCE_HPP

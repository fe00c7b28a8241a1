// Feedforward (eqs 19-20): the voltage that makes the model's velocity follow the reference
// model exactly, u_ff = phi v_rm + gamma u_c + lambda f_d_hat with phi = (1 - a)/b,
// gamma = Ts/b, lambda = bd/b. The sign of lambda follows the model v(k+1) = a v + b u - bd f_d
// (B Lambda = -W_d in the proof), not the "+ bd f_d" printed in eq 18.
#ifndef CRANE_SERVO_FEEDFORWARD_HPP
#define CRANE_SERVO_FEEDFORWARD_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/config.hpp"
#include "crane_servo/numerics.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class Feedforward {
    using N = Numerics<S>;
    using R = typename N::Real;
    using FfPhi = typename N::FfPhi;
    using FfGamma = typename N::FfGamma;
    using FfLambda = typename N::FfLambda;
    using Voltage = typename N::Voltage;

public:
    // Divisions happen here, once, not in the step (in N::Real, rounded once per coefficient;
    // the formulas of DerivedCoefficients, config.hpp).
    void configure(const Axes<typename N::ModelA>& a, const Axes<typename N::ModelB>& b,
                   const Axes<typename N::ModelBd>& bd, typename N::Time ts)
    {
        const R rts = num::to_real(ts);
        for (int i = 0; i < 2; ++i) {
            const R rb = num::to_real(b(i));
            phi_(i) = num::from_real<FfPhi>(detail::feedforward_phi(num::to_real(a(i)), rb));
            gamma_(i) = num::from_real<FfGamma>(detail::feedforward_gamma(rts, rb));
            lambda_(i) = num::from_real<FfLambda>(detail::feedforward_lambda(num::to_real(bd(i)), rb));
        }
    }

    // The coefficients already derived (DerivedCoefficients).
    void configure(const Axes<FfPhi>& phi, const Axes<FfGamma>& gamma, const Axes<FfLambda>& lambda)
    {
        phi_ = phi;
        gamma_ = gamma;
        lambda_ = lambda;
    }

    Axes<Voltage> update(const Axes<typename N::Velocity>& v_rm,
                         const Axes<typename N::Acceleration>& u_c,
                         const Axes<typename N::Force>& fd) const
    {
        return num::mul<Voltage>(phi_, v_rm) + num::mul<Voltage>(gamma_, u_c) +
               num::mul<Voltage>(lambda_, fd);
    }

    const Axes<FfPhi>& phi() const { return phi_; }
    const Axes<FfGamma>& gamma() const { return gamma_; }
    const Axes<FfLambda>& lambda() const { return lambda_; }

private:
    Axes<FfPhi> phi_{Axes<FfPhi>::Zero()};
    Axes<FfGamma> gamma_{Axes<FfGamma>::Zero()};
    Axes<FfLambda> lambda_{Axes<FfLambda>::Zero()};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_FEEDFORWARD_HPP

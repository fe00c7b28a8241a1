// Feedforward (eqs 19-20): the voltage that makes the model's velocity follow the reference
// model exactly, u_ff = phi v_rm + gamma u_c + lambda f_d_hat with phi = (1 - a)/b,
// gamma = Ts/b, lambda = bd/b. The sign of lambda follows the model v(k+1) = a v + b u - bd f_d
// (B Lambda = -W_d in the proof), not the "+ bd f_d" printed in eq 18.
#ifndef CRANE_SERVO_FEEDFORWARD_HPP
#define CRANE_SERVO_FEEDFORWARD_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class Feedforward {
public:
    // Divisions happen here, once, not in the step.
    void configure(const Axes<S>& a, const Axes<S>& b, const Axes<S>& bd, S ts)
    {
        phi_ = (Axes<S>::Constant(lit<S>(1.0)) - a) / b;
        gamma_ = Axes<S>::Constant(ts) / b;
        lambda_ = bd / b;
    }

    Axes<S> update(const Axes<S>& v_rm, const Axes<S>& u_c, const Axes<S>& fd) const
    {
        return phi_ * v_rm + gamma_ * u_c + lambda_ * fd;
    }

    const Axes<S>& phi() const { return phi_; }
    const Axes<S>& gamma() const { return gamma_; }
    const Axes<S>& lambda() const { return lambda_; }

private:
    Axes<S> phi_{Axes<S>::Zero()};
    Axes<S> gamma_{Axes<S>::Zero()};
    Axes<S> lambda_{Axes<S>::Zero()};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_FEEDFORWARD_HPP

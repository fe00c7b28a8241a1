// Cascaded PID position loop of one axis, as an industrial drive has it (the pid baseline).
//
// Outer proportional position loop with speed feedforward, v_set = v_r + kp_x (p_r - y);
// inner PI speed loop u = kp_v (v_set - v_f) + I on the backward-difference speed filtered
// by a first-order lag (v_f += alpha (v_meas - v_f)); the integral is held while the voltage
// saturates in the direction it would grow (conditional integration). Gains by Kessler's
// magnitude optimum (python/crane_servo/controller/baselines/pid.py, design_pid_axis).
// IEEE scalars only.
#ifndef CRANE_SERVO_BASELINES_PID_AXIS_HPP
#define CRANE_SERVO_BASELINES_PID_AXIS_HPP

#include <type_traits>

namespace crane_servo {
namespace baselines {

template <typename S>
struct PidGains {
    S kp_x{0};   // position loop gain [1/s]
    S kp_v{0};   // speed loop gain [V/(m/s)]
    S ki_ts{0};  // kp_v Ts / Ti: integral gain per sample [V/(m/s)]
    S alpha{1};  // speed filter, Ts / (tau + Ts)
    S u_max{0};  // voltage limit [V]
    S ts{0};     // sample time [s]
};

template <typename S>
class PidAxis {
    static_assert(std::is_floating_point<S>::value, "baselines run in float or double");

public:
    explicit PidAxis(const PidGains<S>& g = PidGains<S>{}) : g_(g) {}

    void set_gains(const PidGains<S>& g) { g_ = g; }

    // At rest, the integral preset to `integral` [V] (a hoist's load-holding voltage).
    void reset(S integral = S(0))
    {
        primed_ = false;
        y_prev_ = v_f_ = S(0);
        integral_ = integral;
    }

    struct Output {
        S u_raw;
        S u;
    };

    Output step(S p_r, S v_r, S y)
    {
        const S v_meas = primed_ ? (y - y_prev_) / g_.ts : S(0);
        v_f_ += g_.alpha * (v_meas - v_f_);
        const S error = v_r + g_.kp_x * (p_r - y) - v_f_;
        const S u_raw = g_.kp_v * error + integral_;
        const S u = u_raw > g_.u_max ? g_.u_max : (u_raw < -g_.u_max ? -g_.u_max : u_raw);
        if (u == u_raw || ((u_raw > u) != (error > S(0)))) integral_ += g_.ki_ts * error;
        y_prev_ = y;
        primed_ = true;
        return Output{u_raw, u};
    }

    S speed() const { return v_f_; }
    S integral() const { return integral_; }

private:
    PidGains<S> g_{};
    bool primed_{false};
    S y_prev_{0};
    S v_f_{0};
    S integral_{0};
};

}  // namespace baselines
}  // namespace crane_servo

#endif  // CRANE_SERVO_BASELINES_PID_AXIS_HPP

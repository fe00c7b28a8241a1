// The parts of the enhanced mode (docs/enhanced_mode.md), floating point only:
// - SwingObserver: the linearised pendulum l theta'' = -g theta - a_x - 2 l' theta', driven by
//   the last travel command and the measured rope length, corrected by the angle measured now
//   (current-estimator form): a swing rate far better than the backward difference of a
//   1.53 mrad-quantised angle;
// - ShapedPlan: the travel plan the swing regulator returns the reference to: the LSPB's
//   acceleration steps split in halves half a pendulum period apart (zero-vibration shaping,
//   the period from the measured rope), the lag of the first step caught up by a smooth
//   correction within the first blend, then a smooth correction in t_p of what is left.
// The Python twin (controller/twin/) does the same operations in the same order.
#ifndef CRANE_SERVO_ENHANCED_HPP
#define CRANE_SERVO_ENHANCED_HPP

#include <cmath>
#include <cstdint>

#include "crane_servo/lspb.hpp"
#include "crane_servo/lspb_reference.hpp"  // CRANE_SERVO_NOINLINE
#include "crane_servo/smooth_correction.hpp"

namespace crane_servo {
namespace enhanced {

// A quarter of the pendulum period is kQuarterPeriod sqrt(l / g).
constexpr double kQuarterPeriod = 1.5707963267948966;
// Bound on the shaping's half-split [samples] (a 2.3 m rope at Ts = 10 ms).
constexpr std::uint32_t kShapingHalfMax = 120U;
// Fraction of the first acceleration step delayed by half a pendulum period.
constexpr double kStartLagFraction = 0.25;

// A quarter of the pendulum period in samples, rounded, at most kShapingHalfMax.
template <typename R>
std::uint32_t shaping_half(R rope, R gravity, R ts)
{
    const R samples = static_cast<R>(kQuarterPeriod) * std::sqrt(rope / gravity) / ts +
                      static_cast<R>(0.5);
    if (!(samples < static_cast<R>(kShapingHalfMax))) return kShapingHalfMax;
    return samples > R(0) ? static_cast<std::uint32_t>(samples) : 0U;
}

// sin and cos of a swing angle by their Taylor polynomials (to theta^5 and theta^6): within
// 1.3e-7 below 0.35 rad (the default swing limit; 2 float ulp), 5e-3 at pi/2; a few
// multiplies where sinf/cosf of a small libm cost ~10x that (the Cortex-M4F budget).
template <typename R>
void sincos(R theta, R& s, R& c)
{
    const R t = theta * theta;
    s = theta * (R(1) + t * (R(-1.0 / 6.0) + t * R(1.0 / 120.0)));
    c = R(1) + t * (R(-0.5) + t * (R(1.0 / 24.0) + t * R(-1.0 / 720.0)));
}

// The smooth correction's profile (smooth_correction.hpp) planned with its sums in closed
// form, O(1), and evaluated as the cubic it is in s = i/n:
//   a(s) = a0 (1-s)^2 + A s(1-s) + B s(1-s)(1-2s) = c0 + c1 s + c2 s^2 + c3 s^3.
// The sums: s0 = 1 + (n-1)(2n-1)/(6n), s1 = (n^2-1)/(6n), s2 = 0 (f2 is odd about 1/2 and
// vanishes at 0 and 1), w0 = (n-1) s0 - (n^2-1)/12, w1 = (n^2-1)(n-2)/(12n),
// w2 = (n^2-1)(n^2-4)/(60 n^2).
template <typename R>
class Cubic {
public:
    // From (p0, v0) and acceleration a0 to (target, 0) in n >= 4 samples of the reference
    // model's forward Euler; false (profile unchanged) for n < 4.
    bool plan(std::uint32_t n, R ts, R p0, R v0, R a0, R target)
    {
        if (n < 4U) return false;
        const R nn = static_cast<R>(n);
        const R m = nn * nn - R(1);
        const R s0 = R(1) + (nn - R(1)) * (R(2) * nn - R(1)) / (R(6) * nn);
        const R s1 = m / (R(6) * nn);
        const R w0 = (nn - R(1)) * s0 - m / R(12);
        const R w1 = m * (nn - R(2)) / (R(12) * nn);
        const R w2 = m * (nn * nn - R(4)) / (R(60) * nn * nn);
        const R rhs1 = -v0 / ts - a0 * s0;
        const R rhs2 = (target - p0 - nn * ts * v0) / (ts * ts) - a0 * w0;
        const R a = rhs1 / s1;
        const R b = (s1 * rhs2 - rhs1 * w1) / (s1 * w2);
        c0_ = a0;
        c1_ = R(-2) * a0 + a + b;
        c2_ = a0 - a - R(3) * b;
        c3_ = R(2) * b;
        inv_n_ = R(1) / nn;
        n_ = n;
        return true;
    }

    // The samples of the profile (0: none planned).
    std::uint32_t samples() const { return n_; }

    // a(i); 0 from i = n on.
    R at(std::uint32_t i) const
    {
        if (i >= n_) return R(0);
        const R x = static_cast<R>(i) * inv_n_;
        return c0_ + x * (c1_ + x * (c2_ + x * c3_));
    }

private:
    R c0_{};
    R c1_{};
    R c2_{};
    R c3_{};
    R inv_n_{};
    std::uint32_t n_{0U};
};

}  // namespace enhanced

template <typename R>
class SwingObserver {
public:
    void configure(R gain_theta, R gain_omega, R gravity, R ts)
    {
        gain_theta_ = gain_theta;
        gain_omega_ = gain_omega;
        gravity_ = gravity;
        ts_ = ts;
        half_ts2_ = R(0.5) * ts * ts;  // the step's (0.5 Ts) Ts, once
    }

    void reset() { has_previous_ = false; }

    // The estimate of this step from the angle measured now, the measured rope and the rope
    // speed (reference); the first step after a reset takes the angle and a zero rate.
    void update(R y_theta, R rope, R rope_speed)
    {
        if (!has_previous_) {
            theta_ = y_theta;
            omega_ = R(0);
            has_previous_ = true;
            return;
        }
        const R alpha = -(gravity_ * theta_ + command_ + R(2) * rope_speed * omega_) / rope;
        const R theta_pred = theta_ + ts_ * omega_ + half_ts2_ * alpha;
        const R omega_pred = omega_ + ts_ * alpha;
        const R innovation = y_theta - theta_pred;
        theta_ = theta_pred + gain_theta_ * innovation;
        omega_ = omega_pred + gain_omega_ * innovation;
    }

    // The travel command acceleration of this step (the next prediction's input).
    void set_command(R a_x) { command_ = a_x; }

    R theta() const { return theta_; }
    R omega() const { return omega_; }

private:
    R gain_theta_{};
    R gain_omega_{};
    R gravity_{};
    R ts_{};
    R half_ts2_{};
    R theta_{};
    R omega_{};
    R command_{};
    bool has_previous_{false};
};

// The travel plan of one move (IEEE scalars; `Profile` is the sequencer's Lspb<S>). The
// LSPB's acceleration is a on [0, t1), 0 on [t1, t2), -a on [t2, t3), 0 after: the step
// samples and a are taken from the profile once per move.
template <typename R>
class ShapedPlan {
public:
    // rope_max bounds every measured rope (a longer one faults), hence the half-split.
    void configure(R ts, std::uint32_t n_final, std::uint32_t n_correction, R rope_max,
                   R gravity)
    {
        ts_ = ts;
        n_final_ = n_final;
        n_correction_ = n_correction;
        correction_start_ = n_final + n_correction / 8U;
        damping_end_ = n_final + n_correction - n_correction / 4U;
        last_ = n_final + n_correction - 1U;
        reach_ = 2U * enhanced::shaping_half(rope_max, gravity, ts);
    }

    // The plan starts where the reference is (at rest); the start is shaped when the first
    // blend leaves room to catch the lag up (4 h0 <= N_b).
    template <typename Profile>
    void start(const Profile& travel, R x0, R v0, R rope, R gravity, R target)
    {
        x_plan_ = x0;
        v_plan_ = v0;
        target_ = target;
        catch_up_ = enhanced::Cubic<R>{};
        correction_ = enhanced::Cubic<R>{};
        a_ = static_cast<R>(travel.acceleration(0U));
        lagged_ = static_cast<R>(enhanced::kStartLagFraction) * a_;
        t1_ = travel.blend_samples();
        t2_ = t1_ + travel.cruise_samples();
        t3_ = t2_ + t1_;
        lead_from_ = (t2_ + t3_ + 1U) / 2U;  // second half of the deceleration
        const std::uint32_t h0 = enhanced::shaping_half(rope, gravity, ts_);
        start_half_ = 4U * h0 <= t1_ ? h0 : 0U;
        start_end_ = 2U * start_half_;
        catch_end_ = start_end_;  // until plan_catch_up
        // the windows [t - reach, t + reach) of the three steps (unsigned: t >= reach or 0)
        const std::uint32_t t[3] = {t1_, t2_, t3_};
        for (int i = 0; i < 3; ++i) {
            lo_[i] = t[i] > reach_ ? t[i] - reach_ : 0U;
            hi_[i] = t[i] + reach_;
        }
    }

    // Idle (or a user's reference): the plan is the reference.
    void follow(R x, R v)
    {
        x_plan_ = x;
        v_plan_ = v;
    }

    std::uint32_t correction_start() const { return correction_start_; }
    // Swing terms on up to here (the last quarter of t_p without them), and the move's last.
    std::uint32_t damping_end() const { return damping_end_; }
    std::uint32_t last_sample() const { return last_; }

    // The plan's acceleration at sample j; the shaping's half-split from the measured rope.
    R acceleration(std::uint32_t j, R rope, R gravity) const
    {
        const std::uint32_t start = correction_start_;
        if (j >= start) return correction_.at(j - start);
        R a;
        // The windows are ordered (t1 <= t2 <= t3, one reach): only the last one j has
        // entered can hold it.
        const bool near_step =
            j >= lo_[2] ? j < hi_[2] : (j >= lo_[1] ? j < hi_[1] : (j >= lo_[0] && j < hi_[0]));
        if (near_step) {
            // h is kept while the rope stays in the interval that rounds to it
            if (!(rope >= rope_lo_ && rope < rope_hi_)) update_half(rope, gravity);
            const std::uint32_t h = half_;
            // the last step's split leads in the second half of the deceleration (docs)
            const std::uint32_t lag = j >= lead_from_ ? lead_lag_ : h;
            const std::uint32_t back = j > lag ? j - lag : 0U;
            a = R(0.5) * (lspb(back) + lspb(j + 2U * h - lag));
        } else {
            // no step within reach: both halves are a(j), and (a + a)/2 = a exactly
            a = lspb(j);
        }
        if (start_half_ != 0U) {
            if (j < start_end_) {
                a -= lagged_;
            } else if (j < catch_end_) {
                a += catch_up_.at(j - start_end_);
            } else {
                a += R(0);  // what at() gives after the catch-up (a -0 becomes +0, as there)
            }
        }
        return a;
    }

    // After the step of sample j (now j + 1 follows) that used the plan acceleration a_used.
    void advance(std::uint32_t j, R a_used)
    {
        x_plan_ += ts_ * v_plan_;
        v_plan_ += ts_ * a_used;
        const std::uint32_t next = j + 1U;
        if (start_half_ != 0U && next == start_end_) plan_catch_up(t1_ - start_end_);
        if (next == correction_start_) plan_correction(a_used);
    }

    R position() const { return x_plan_; }
    R velocity() const { return v_plan_; }

private:
    // h = shaping_half(rope) and the ropes [g ((h - 1/2) Ts / (pi/2))^2,
    // g ((h + 1/2) Ts / (pi/2))^2) that round to it. Out of line: rare (the rope leaves its
    // interval), and its sqrt call would cost the per-step path register saves.
    CRANE_SERVO_NOINLINE void update_half(R rope, R gravity) const
    {
        const std::uint32_t h = enhanced::shaping_half(rope, gravity, ts_);
        const R k = ts_ / static_cast<R>(enhanced::kQuarterPeriod);
        const R lo = (static_cast<R>(h) - R(0.5)) * k;
        const R hi = (static_cast<R>(h) + R(0.5)) * k;
        half_ = h;
        lead_lag_ = (2U * h + 2U) / 5U;
        rope_lo_ = h == 0U ? R(0) : gravity * lo * lo;
        rope_hi_ = h >= enhanced::kShapingHalfMax ? R(1e30) : gravity * hi * hi;
    }

    // The LSPB's acceleration at sample k.
    R lspb(std::uint32_t k) const
    {
        if (k < t1_) return a_;
        if (k < t2_) return R(0);
        return k < t3_ ? -a_ : R(0);
    }


    // Out of the per-step path, once per move each (the sums in closed form: O(1)).
    // The plan is behind the LSPB by what the lagged quarter of the first step missed over
    // its 2 h0 samples (the LSPB accelerates at a over them): dv = -a/4 (2 h0) Ts,
    // dp = -a/4 Ts^2 h0 (2 h0 - 1) (the Euler sums).
    CRANE_SERVO_NOINLINE void plan_catch_up(std::uint32_t n)
    {
        const R lagged = lagged_;
        const R h0 = static_cast<R>(start_half_);
        const R dv = -lagged * (R(2) * h0) * ts_;
        const R dp = -lagged * ts_ * ts_ * h0 * (R(2) * h0 - R(1));
        (void)catch_up_.plan(n, ts_, dp, dv, R(0), R(0));
        catch_end_ = start_end_ + catch_up_.samples();
    }
    CRANE_SERVO_NOINLINE void plan_correction(R a0)
    {
        (void)correction_.plan(n_final_ + n_correction_ - correction_start_, ts_, x_plan_,
                               v_plan_, a0, target_);
    }

    R ts_{};
    std::uint32_t n_final_{0U};
    std::uint32_t n_correction_{0U};
    R x_plan_{};
    R v_plan_{};
    R target_{};
    R a_{};
    R lagged_{};  // the start's lagged part, kStartLagFraction a
    std::uint32_t t1_{0U};
    std::uint32_t t2_{0U};
    std::uint32_t t3_{0U};
    std::uint32_t lead_from_{0U};
    std::uint32_t start_half_{0U};
    std::uint32_t start_end_{0U};
    std::uint32_t catch_end_{0U};  // end of the planned catch-up (start_end_ before)
    std::uint32_t reach_{0U};
    std::uint32_t lo_[3]{};
    std::uint32_t hi_[3]{};
    std::uint32_t correction_start_{0U};
    std::uint32_t damping_end_{0U};
    std::uint32_t last_{0U};
    // The half-split and the rope interval it holds for (update_half).
    mutable R rope_lo_{1};
    mutable R rope_hi_{0};  // empty: the first use computes
    mutable std::uint32_t half_{0U};
    mutable std::uint32_t lead_lag_{0U};
    enhanced::Cubic<R> catch_up_{};
    enhanced::Cubic<R> correction_{};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_ENHANCED_HPP

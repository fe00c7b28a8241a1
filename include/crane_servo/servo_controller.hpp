// The servo controller of Fig. 2: reference model, observer, computed disturbance,
// feedforward, state feedback and swing damping, sequenced by a move. One step() is
// docs/algorithm.md "One step" exactly; nothing is allocated, nothing throws.
#ifndef CRANE_SERVO_SERVO_CONTROLLER_HPP
#define CRANE_SERVO_SERVO_CONTROLLER_HPP

#include <cstdint>
#include <type_traits>

#include "crane_servo/axes.hpp"
#include "crane_servo/config.hpp"
#include "crane_servo/disturbance.hpp"
#include "crane_servo/feedforward.hpp"
#include "crane_servo/move_sequencer.hpp"
#include "crane_servo/observer.hpp"
#include "crane_servo/reference_model.hpp"
#include "crane_servo/scalar_traits.hpp"
#include "crane_servo/signals.hpp"
#include "crane_servo/state_feedback.hpp"
#include "crane_servo/status.hpp"
#include "crane_servo/swing_damping.hpp"

namespace crane_servo {

template <typename S>
class ServoController {
    static_assert(std::is_trivially_copyable<S>::value,
                  "the scalar must be a plain value type (no heap, no ownership)");

public:
    // Validates and takes the configuration. On refusal the controller is left as it was.
    // On success it must be reset() before it moves or steps.
    ConfigStatus configure(const Config<S>& config)
    {
        const ConfigStatus status = validate(config);
        if (status != ConfigStatus::kOk) return status;

        const AxisConfig<S>& x = config.travel;
        const AxisConfig<S>& l = config.hoist;
        const auto pair = [](S travel, S hoist) { return Axes<S>(travel, hoist); };

        const Axes<S> a = pair(x.a, l.a);
        const Axes<S> b = pair(x.b, l.b);
        const Axes<S> bd = pair(x.bd, l.bd);
        reference_.configure(config.ts);
        observer_.configure({a, b, bd, pair(x.l_pos, l.l_pos), pair(x.l_vel, l.l_vel)},
                            config.ts);
        disturbance_.configure({pair(x.c, l.c), pair(x.alpha1, l.alpha1),
                                pair(x.alpha2, l.alpha2), config.mass, config.gravity});
        feedforward_.configure(a, b, bd, config.ts);
        feedback_.configure(pair(x.k_pos, l.k_pos), pair(x.k_vel, l.k_vel));
        swing_.configure(config.k_theta, config.ts);
        sequencer_.configure({pair(x.accel_max, l.accel_max), pair(x.speed_max, l.speed_max),
                              config.rope_min, config.rope_max, config.ts, config.n_final,
                              config.n_correction});
        u_max_ = pair(x.u_max, l.u_max);
        ts_ = config.ts;
        rope_min_ = config.rope_min;
        rope_max_ = config.rope_max;
        swing_limit_ = config.swing_limit;
        configured_ = true;
        is_reset_ = false;
        return ConfigStatus::kOk;
    }

    // Reference model and estimate := [x0, 0, l0, 0], no move, dtheta unknown, faults cleared.
    Status reset(S x0, S l0)
    {
        using T = ScalarTraits<S>;
        if (!configured_) return Status::kNotConfigured;
        if (!T::isfinite(x0) || !T::isfinite(l0)) return Status::kInitialState;
        const Axes<S> position(x0, l0);
        reference_.reset(position);
        observer_.reset(position);
        swing_.reset();
        sequencer_.reset();
        latched_faults_ = 0U;
        signals_ = Signals<S>{};
        is_reset_ = true;
        return Status::kOk;
    }

    // Starts a trip from the current reference position (docs/algorithm.md "A move").
    Status start_move(S x_target, S l_target, HoistZone zone)
    {
        const Status ready = readiness();
        if (ready != Status::kOk) return ready;
        return sequencer_.start(reference_.state().position, Axes<S>(x_target, l_target), zone);
    }

    // One control step. Writes the applied voltages to u (0 V on any status but kOk).
    Status step(S y_x, S y_l, S y_theta, Axes<S>& u)
    {
        using T = ScalarTraits<S>;
        u = Axes<S>::Zero();
        const Status ready = readiness();
        if (ready != Status::kOk) return ready;

        // Step 0: a bad measurement, or an earlier one, commands 0 V and changes no state.
        const Eigen::Array<S, 3, 1> y(y_x, y_l, y_theta);
        const std::uint32_t faults =
            latched_faults_ != 0U ? (latched_faults_ | fault::kLatched) : check(y);
        if (faults != 0U) return fail(faults, y);

        // Step 1: t_p correction, applied before the reference state is used.
        const AxesState<S> reference = sequencer_.correct(reference_.state());
        const Phase phase = sequencer_.phase();
        std::uint32_t flags = sequencer_.active() ? flag::kMoving : 0U;

        // Steps 2-3: swing rate and command accelerations; damping in the motion phase only.
        const S dtheta = swing_.rate(y_theta);
        const S sin_theta = T::sin(y_theta);
        const S cos_theta = T::cos(y_theta);
        const Axes<S> a_r = sequencer_.acceleration();
        Axes<S> u_c = a_r;
        if (phase == Phase::kMotion) {
            u_c(kTravel) = swing_.command(a_r(kTravel), dtheta, cos_theta);
            flags |= flag::kSwingDamping;
        } else if (phase == Phase::kCorrection) {
            flags |= flag::kCorrection;
        }

        // Step 4: computed disturbance, friction signed by the reference velocity at the end
        // of the sample, v_rm + Ts u_c.
        const Axes<S> v_ref = reference.velocity + ts_ * u_c;
        const Axes<S> fd =
            disturbance_.update(u_c, {y_l, sin_theta, cos_theta, dtheta}, v_ref);

        // Steps 5-7: feedforward (eq 19), feedback (eq 13), saturation.
        const Axes<S> u_ff = feedforward_.update(reference.velocity, u_c, fd);
        const Axes<S> u_fb = feedback_.update(reference, observer_.state());
        const Axes<S> u_raw = u_fb + u_ff;
        // Only reachable with absurd finite inputs (overflow); keeps NaN out of the state.
        if (!T::isfinite(u_raw(kTravel)) || !T::isfinite(u_raw(kHoist))) {
            return fail(fault::kNonFinite, y);
        }
        const Axes<S> u_applied = saturate(u_raw, flags);

        Signals<S>& s = signals_;
        s.sample = sequencer_.sample();
        s.phase = phase;
        s.faults = 0U;
        s.flags = flags;
        s.y = y;
        s.dtheta = dtheta;
        s.reference = reference;
        s.estimate = observer_.state();
        s.a_r = a_r;
        s.u_c = u_c;
        s.fd_hat = fd;
        s.u_ff = u_ff;
        s.u_fb = u_fb;
        s.u_raw = u_raw;
        s.u = u_applied;

        // Steps 8-10: observer fed the applied voltage, reference model, swing memory.
        observer_.update(Axes<S>(y_x, y_l), u_applied, fd);
        reference_.set_state(reference);
        reference_.update(u_c);
        swing_.update(y_theta);
        sequencer_.advance();
        u = u_applied;
        return Status::kOk;
    }

    bool configured() const { return configured_; }
    bool moving() const { return sequencer_.active(); }
    bool faulted() const { return latched_faults_ != 0U; }
    const Signals<S>& signals() const { return signals_; }
    const AxesState<S>& reference() const { return reference_.state(); }
    const AxesState<S>& estimate() const { return observer_.state(); }
    const MoveSequencer<S>& sequencer() const { return sequencer_; }
    const Feedforward<S>& feedforward() const { return feedforward_; }

private:
    Status readiness() const
    {
        if (!configured_) return Status::kNotConfigured;
        if (!is_reset_) return Status::kNotReset;
        return Status::kOk;
    }

    // Measurement check (step 0): theorem condition i and a physical rope.
    std::uint32_t check(const Eigen::Array<S, 3, 1>& y) const
    {
        using T = ScalarTraits<S>;
        const S y_l = y(1);
        const S y_theta = y(2);
        std::uint32_t faults = 0U;
        if (!T::isfinite(y(0)) || !T::isfinite(y_l) || !T::isfinite(y_theta)) {
            faults |= fault::kNonFinite;
        }
        if (T::isfinite(y_l) &&
            !(y_l > lit<S>(0.0) && y_l >= rope_min_ && y_l <= rope_max_)) {
            faults |= fault::kRopeLength;
        }
        if (T::isfinite(y_theta) && !(T::abs(y_theta) < swing_limit_)) {
            faults |= fault::kSwingAngle;
        }
        return faults;
    }

    // Safe state: the trace shows the measurements and the untouched states, nothing computed.
    Status fail(std::uint32_t faults, const Eigen::Array<S, 3, 1>& y)
    {
        if (latched_faults_ == 0U) latched_faults_ = faults;
        Signals<S> s{};
        s.sample = sequencer_.sample();
        s.phase = sequencer_.phase();
        s.faults = faults;
        s.flags = sequencer_.active() ? flag::kMoving : 0U;
        s.y = y;
        s.reference = reference_.state();
        s.estimate = observer_.state();
        signals_ = s;
        return Status::kFault;
    }

    Axes<S> saturate(const Axes<S>& u_raw, std::uint32_t& flags) const
    {
        constexpr std::uint32_t kSaturated[2] = {flag::kSaturatedTravel, flag::kSaturatedHoist};
        Axes<S> u = u_raw;
        for (int i = 0; i < 2; ++i) {
            if (u_raw(i) > u_max_(i)) {
                u(i) = u_max_(i);
                flags |= kSaturated[i];
            } else if (u_raw(i) < -u_max_(i)) {
                u(i) = -u_max_(i);
                flags |= kSaturated[i];
            }
        }
        return u;
    }

    ReferenceModel<S> reference_{};
    Observer<S> observer_{};
    ComputedDisturbance<S> disturbance_{};
    Feedforward<S> feedforward_{};
    StateFeedback<S> feedback_{};
    SwingDamping<S> swing_{};
    MoveSequencer<S> sequencer_{};
    Signals<S> signals_{};
    Axes<S> u_max_{Axes<S>::Zero()};
    S ts_{};
    S rope_min_{};
    S rope_max_{};
    S swing_limit_{};
    std::uint32_t latched_faults_{0U};
    bool configured_{false};
    bool is_reset_{false};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_SERVO_CONTROLLER_HPP

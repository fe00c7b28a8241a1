// The servo controller of Fig. 2: the servo law (observer, computed disturbance, feedforward,
// state feedback, swing damping) tracking a reference sample from a reference source
// (reference_source.hpp): the paper's LSPB + t_p (LspbReference, start_move/step) or a
// user's (step_with_reference, step_with). One step() is docs/algorithm.md "One step"
// exactly; nothing is allocated, nothing throws.
#ifndef CRANE_SERVO_SERVO_CONTROLLER_HPP
#define CRANE_SERVO_SERVO_CONTROLLER_HPP

#include <cstdint>
#include <type_traits>

#include "crane_servo/axes.hpp"
#include "crane_servo/config.hpp"
#include "crane_servo/disturbance.hpp"
#include "crane_servo/enhanced.hpp"
#include "crane_servo/feedforward.hpp"
#include "crane_servo/lspb_reference.hpp"
#include "crane_servo/move_sequencer.hpp"
#include "crane_servo/numerics.hpp"
#include "crane_servo/observer.hpp"
#include "crane_servo/reference_model.hpp"
#include "crane_servo/reference_source.hpp"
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
    // Quantity types (all S for double and float; see numerics.hpp).
    using N = Numerics<S>;
    using Position = typename N::Position;
    using Velocity = typename N::Velocity;
    using Acceleration = typename N::Acceleration;
    using Angle = typename N::Angle;
    using AngleRate = typename N::AngleRate;
    using Trig = typename N::Trig;
    using Force = typename N::Force;
    using Voltage = typename N::Voltage;
    using Measurement = typename N::Measurement;

    // Validates and takes the configuration. On refusal the controller is left as it was.
    // On success it must be reset() before it moves or steps.
    ConfigStatus configure(const Config<S>& config) { return configure(prepare(config)); }

    // The same from a prepared configuration (prepare(): validated, coefficients derived), e.g.
    // one a firmware prepared at compile time: no validation or derivation code runs here.
    ConfigStatus configure(const PreparedConfig<S>& prepared)
    {
        if (prepared.status != ConfigStatus::kOk) return prepared.status;
        const Config<S>& config = prepared.config;
        const DerivedCoefficients<S>& d = prepared.derived;
        const AxisConfig<S>& x = config.travel;
        const AxisConfig<S>& l = config.hoist;
        const auto pair = [](auto travel, auto hoist) {
            return Axes<decltype(travel)>(travel, hoist);
        };

        const auto a = pair(x.a, l.a);
        const auto b = pair(x.b, l.b);
        const auto bd = pair(x.bd, l.bd);
        // The enhanced mode plans its own travel reference (ShapedPlan): the paper's source
        // then only integrates the reference model and sequences the move.
        enhanced_ = config.mode == ControllerMode::kEnhanced;
        reference_.configure(config.ts, enhanced_ ? CorrectionMode::kPaper : config.correction,
                             static_cast<const SmoothConstants<S>&>(d));
        if (enhanced_) {
            if constexpr (kWithEnhanced) {
                const EnhancedConfig<S>& e = config.enhanced;
                observer_.configure({a, b, bd, pair(e.travel_l_pos, e.hoist_l_pos),
                                     pair(e.travel_l_vel, e.hoist_l_vel)},
                                    config.ts);
                enhanced_config_ = e;
                swing_observer_.configure(e.obs_theta, e.obs_omega, config.gravity, config.ts);
                plan_.configure(config.ts, config.n_final, config.n_correction, config.rope_max,
                                config.gravity);
                gravity_ = config.gravity;
                inv_gravity_ = R(1) / config.gravity;
            }
        } else {
            observer_.configure({a, b, bd, pair(x.l_pos, l.l_pos), pair(x.l_vel, l.l_vel)},
                                config.ts);
        }
        disturbance_.configure({pair(x.c, l.c), pair(x.alpha1, l.alpha1),
                                pair(x.alpha2, l.alpha2), config.mass, config.gravity},
                               pair(d.cm[kTravel], d.cm[kHoist]));
        feedforward_.configure(pair(d.phi[kTravel], d.phi[kHoist]),
                               pair(d.gamma[kTravel], d.gamma[kHoist]),
                               pair(d.lambda[kTravel], d.lambda[kHoist]));
        feedback_.configure(pair(x.k_pos, l.k_pos), pair(x.k_vel, l.k_vel));
        swing_.configure(config.k_theta, config.ts, d.inv_ts);
        reference_.sequencer().configure({pair(x.accel_max, l.accel_max), pair(x.speed_max, l.speed_max),
                              config.rope_min, config.rope_max, config.ts, config.n_final,
                              config.n_correction},
                             d.half_correction_time, d.inv_half_correction_time,
                             static_cast<const LspbAxesConstants<S>&>(d));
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
    Status reset(Position x0, Position l0)
    {
        if (!configured_) return Status::kNotConfigured;
        if (!num::isfinite(x0) || !num::isfinite(l0)) return Status::kInitialState;
        // The start state must be one a measurement could report (docs/algorithm.md
        // "Plausibility"): the observer starts there.
        if (!(l0 >= rope_min_ && l0 <= rope_max_)) return Status::kResetRange;
        if constexpr (!num::fixed_v<Position>) {
            if (!(num::abs(x0) <= lit<Position>(kTravelLimit))) return Status::kResetRange;
        }
        const Axes<Position> position(x0, l0);
        reference_.reset(position);
        observer_.reset(position);
        swing_.reset();
        if constexpr (kWithEnhanced) {
            swing_observer_.reset();
            d_hat_ = Axes<Force>::Zero();
            plan_.follow(x0, num::zero<Velocity>());
        }
        latched_faults_ = 0U;
        signals_ = Signals<S>{};
        is_reset_ = true;
        return Status::kOk;
    }

    // Starts a trip from the current reference position (docs/algorithm.md "A move").
    Status start_move(Position x_target, Position l_target, HoistZone zone)
    {
        const Status ready = readiness();
        if (ready != Status::kOk) return ready;
        const Status started = reference_.start(Axes<Position>(x_target, l_target), zone);
        if constexpr (kWithEnhanced) {
            if (started == Status::kOk && enhanced_) {
                const AxesState<S>& r = reference_.state();
                plan_.start(reference_.sequencer().travel_profile(), r.position(kTravel),
                            r.velocity(kTravel), r.position(kHoist), gravity_,
                            reference_.sequencer().travel_target());
            }
        }
        return started;
    }

    // One control step tracking the paper's reference source (LSPB + t_p). Writes the applied
    // voltages to u (0 V on any status but kOk).
    Status step(Position y_x, Position y_l, Angle y_theta, Axes<Voltage>& u)
    {
        u = Axes<Voltage>::Zero();
        const Status ready = readiness();
        if (ready != Status::kOk) return ready;
        if constexpr (kWithEnhanced) {
            // straight to the enhanced law: run()'s register saves are the paper law's
            if (enhanced_) return run_enhanced(reference_, y_x, y_l, y_theta, u);
        }
        return run(reference_, y_x, y_l, y_theta, u);
    }

    // One step tracking a user's reference sample instead (an external trajectory). Refused
    // with kBusy while a planned move runs. The sample index reported is the controller's
    // (counting since reset); afterwards the paper's reference model holds the sample's state
    // advanced by this step, so that a later start_move() plans from there.
    Status step_with_reference(const ReferenceSample<S>& sample, Position y_x, Position y_l,
                               Angle y_theta, Axes<Voltage>& u)
    {
        ReferenceSample<S> r = sample;
        r.sample = reference_.sample_index();
        ExternalReference<S> source(r);
        return step_with(source, y_x, y_l, y_theta, u);
    }

    // The same with any reference source (reference_source.hpp).
    template <typename Source>
    Status step_with(Source& source, Position y_x, Position y_l, Angle y_theta,
                     Axes<Voltage>& u)
    {
        u = Axes<Voltage>::Zero();
        const Status ready = readiness();
        if (ready != Status::kOk) return ready;
        if (reference_.active()) return Status::kBusy;
        FollowingSource<Source> following{source, reference_};
        return run(following, y_x, y_l, y_theta, u);
    }

    // A step whose measurements the caller could not represent in the controller's types
    // (fixed point: outside a format's range, or not finite): the safe state of step 0 with
    // the given fault bits, latched like any other fault; y is what the caller could keep.
    Status reject_measurement(std::uint32_t faults, Position y_x, Position y_l, Angle y_theta)
    {
        const Status ready = readiness();
        if (ready != Status::kOk) return ready;
        const std::uint32_t all = latched_faults_ != 0U ? (latched_faults_ | fault::kLatched)
                                                        : faults;
        return fail(all, N::measurement(y_x, y_l, y_theta), reference_.held());
    }

    bool configured() const { return configured_; }
    bool moving() const { return reference_.active(); }
    bool faulted() const { return latched_faults_ != 0U; }
    const Signals<S>& signals() const { return signals_; }
    const AxesState<S>& reference() const { return reference_.state(); }
    const LspbReference<S>& reference_source() const { return reference_; }
    const AxesState<S>& estimate() const { return observer_.state(); }
    const MoveSequencer<S>& sequencer() const { return reference_.sequencer(); }
    const Feedforward<S>& feedforward() const { return feedforward_; }

private:
    // A user's source whose steps the paper's reference model follows (see step_with).
    template <typename Source>
    struct FollowingSource {
        Source& source;
        LspbReference<S>& paper;
        ReferenceSample<S> sample() const { return source.sample(); }
        ReferenceSample<S> held() const { return source.held(); }
        void advance(const ReferenceSample<S>& used, const Axes<Acceleration>& u_c)
        {
            source.advance(used, u_c);
            paper.advance(used, u_c);
        }
    };

    // The servo law (docs/algorithm.md "One step") on the reference sample of a source.
    template <typename Source>
    Status run(Source& source, Position y_x, Position y_l, Angle y_theta, Axes<Voltage>& u)
    {
        if constexpr (kWithEnhanced) {
            if (enhanced_) return run_enhanced(source, y_x, y_l, y_theta, u);
        }
        num::take_saturation<Voltage>();  // fixed point: this step reports its own clamps

        // Step 0: a bad measurement, or an earlier one, commands 0 V and changes no state.
        const Measurement y = N::measurement(y_x, y_l, y_theta);
        const std::uint32_t faults =
            latched_faults_ != 0U ? (latched_faults_ | fault::kLatched) : check(y);
        if (faults != 0U) return fail(faults, y, source.held());

        // Step 1: the reference sample (the paper's t_p correction applied before use).
        const ReferenceSample<S> r = source.sample();
        const AxesState<S>& reference = r.state;
        std::uint32_t flags = state_flags(r.phase);

        // Steps 2-3: swing rate and command accelerations; damping where the source says.
        const AngleRate dtheta = swing_.rate(y_theta);
        Trig sin_theta;
        Trig cos_theta;
        num::sincos(y_theta, sin_theta, cos_theta);
        const Axes<Acceleration>& a_r = r.acceleration;
        Axes<Acceleration> u_c = a_r;
        if (r.swing_damping) {
            u_c(kTravel) = swing_.command(a_r(kTravel), dtheta, cos_theta);
            flags |= flag::kSwingDamping;
        }

        // Step 4: computed disturbance, friction signed by the reference velocity at the end
        // of the sample, v_rm + Ts u_c.
        const Axes<Velocity> v_ref = reference.velocity + num::mul<Velocity>(ts_, u_c);
        const Axes<Force> fd =
            disturbance_.update(u_c, {y_l, sin_theta, cos_theta, dtheta}, v_ref);

        // Steps 5-7: feedforward (eq 19), feedback (eq 13), saturation.
        const Axes<Voltage> u_ff = feedforward_.update(reference.velocity, u_c, fd);
        const Axes<Voltage> u_fb = feedback_.update(reference, observer_.state());
        const Axes<Voltage> u_raw = u_fb + u_ff;
        // Only reachable with absurd finite inputs (overflow); keeps NaN out of the state.
        if (!num::isfinite(u_raw(kTravel)) || !num::isfinite(u_raw(kHoist))) {
            return fail(fault::kNonFinite, y, source.held());
        }
        const Axes<Voltage> u_applied = saturate(u_raw, flags);

        Signals<S>& s = signals_;
        s.sample = r.sample;
        s.phase = r.phase;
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

        // Steps 8-10: observer fed the applied voltage, reference source, swing memory.
        observer_.update(Axes<Position>(y_x, y_l), u_applied, fd);
        source.advance(r, u_c);
        swing_.update(y_theta);
        // Fixed point: a value clamped to its format anywhere in this step (docs/algorithm.md
        // "Fixed-point saturation"): the step stands, flagged.
        if (num::take_saturation<Voltage>()) signals_.flags |= flag::kFixedSaturated;
        u = u_applied;
        return Status::kOk;
    }

    // The enhanced servo law (docs/enhanced_mode.md "One step"), IEEE scalars. The paper's
    // source gives the reference model and the move's phase; the travel acceleration comes
    // from the shaped plan, which the swing regulator returns the reference to.
    template <typename Source>
    Status run_enhanced(Source& source, Position y_x, Position y_l, Angle y_theta,
                        Axes<Voltage>& u)
    {
        constexpr bool kPlan = std::is_same<Source, LspbReference<S>>::value;
        const Measurement y = N::measurement(y_x, y_l, y_theta);
        // Every measurement in range (a NaN fails each comparison; rope_min > 0 and the
        // limits are finite, validated) is what check() passes: its bits only otherwise.
        const bool plausible = num::abs(y_x) <= lit<Position>(kTravelLimit) &&
                               y_l >= rope_min_ && y_l <= rope_max_ &&
                               num::abs(y_theta) < swing_limit_;
        const std::uint32_t faults = latched_faults_ != 0U
                                         ? (latched_faults_ | fault::kLatched)
                                         : (plausible ? 0U : check(y));
        if (faults != 0U) return fail(faults, y, source.held());

        // Step 1: the reference sample; the plan's travel acceleration, shaped with the
        // pendulum period of the measured rope.
        ReferenceSample<S> r;
        const bool moving = reference_.active();
        if constexpr (kPlan) {
            r = reference_.held();
            if (moving) {
                r.acceleration(kHoist) = reference_.sequencer().hoist_profile().acceleration(r.sample);
                r.acceleration(kTravel) = plan_.acceleration(r.sample, y_l, gravity_);
                // the swing terms rest in the last quarter of t_p (docs)
                r.swing_damping = r.sample < plan_.damping_end();
            }
        } else {
            r = source.sample();
        }
        const AxesState<S>& reference = r.state;
        std::uint32_t flags = state_flags(r.phase);

        // Steps 2-3: swing observer; the swing regulator on the swing about the plan's
        // quasi-static angle and on the reference's excursion from the plan.
        swing_observer_.update(y_theta, y_l, reference.velocity(kHoist));
        const AngleRate omega = swing_observer_.omega();
        const Angle theta = swing_observer_.theta();
        const EnhancedConfig<S>& e = enhanced_config_;
        const Axes<Acceleration>& a_r = r.acceleration;
        Axes<Acceleration> u_c = a_r;
        const bool planned = kPlan && moving;
        if (planned) {
            const Position dx = reference.position(kTravel) - plan_.position();
            const Velocity dv = reference.velocity(kTravel) - plan_.velocity();
            u_c(kTravel) = a_r(kTravel) - e.k_excursion * dx - e.k_excursion_rate * dv;
        }
        if (r.swing_damping) {
            const Angle swing = theta + a_r(kTravel) * inv_gravity_;
            u_c(kTravel) += e.k_angle * swing + e.k_rate * omega;
            flags |= flag::kSwingDamping;
        }

        // Step 4: computed disturbance from the estimate (travel friction signed by the plan,
        // which the regulator does not move), plus the estimated constant disturbances.
        Trig sin_theta;
        Trig cos_theta;
        enhanced::sincos(theta, sin_theta, cos_theta);
        Axes<Velocity> v_ref;
        v_ref(kHoist) = reference.velocity(kHoist) + ts_ * u_c(kHoist);
        v_ref(kTravel) = planned ? plan_.velocity() + ts_ * a_r(kTravel)
                                 : reference.velocity(kTravel) + ts_ * u_c(kTravel);
        const Axes<Force> fd = disturbance_.update(u_c, {y_l, sin_theta, cos_theta, omega}, v_ref);
        const Axes<Force> fd_total = fd + d_hat_;

        // Steps 5-7: feedforward, feedback, saturation.
        const Axes<Voltage> u_ff = feedforward_.update(reference.velocity, u_c, fd_total);
        const Axes<Voltage> u_fb = feedback_.update(reference, observer_.state());
        const Axes<Voltage> u_raw = u_fb + u_ff;
        if (!num::isfinite(u_raw(kTravel)) || !num::isfinite(u_raw(kHoist))) {
            return fail(fault::kNonFinite, y, source.held());
        }
        const Axes<Voltage> u_applied = saturate(u_raw, flags);

        Signals<S>& s = signals_;
        s.sample = r.sample;
        s.phase = r.phase;
        s.faults = 0U;
        s.flags = flags;
        s.y = y;
        s.dtheta = omega;
        s.reference = reference;
        s.estimate = observer_.state();
        s.a_r = a_r;
        s.u_c = u_c;
        s.fd_hat = fd_total;
        s.u_ff = u_ff;
        s.u_fb = u_fb;
        s.u_raw = u_raw;
        s.u = u_applied;

        // Step 8: the augmented observers, fed the applied voltage.
        const Axes<Position> y_pos(y_x, y_l);
        const Axes<Position> innovation = y_pos - observer_.state().position;
        observer_.update(y_pos, u_applied, fd_total);
        const Force bound = e.dist_max;
        const Force d_x = d_hat_(kTravel) + e.travel_l_dist * innovation(kTravel);
        const Force d_l = d_hat_(kHoist) + e.hoist_l_dist * innovation(kHoist);
        d_hat_(kTravel) = d_x > bound ? bound : (d_x < -bound ? -bound : d_x);
        d_hat_(kHoist) = d_l > bound ? bound : (d_l < -bound ? -bound : d_l);

        // Steps 9-10: reference (the move's last step lands the travel on the target, as the
        // smooth correction does), plan, swing memory.
        const bool last = planned && r.sample == plan_.last_sample();
        if (last) {
            ReferenceSample<S> used = r;
            used.state.position(kTravel) = reference_.sequencer().travel_target();
            used.state.velocity(kTravel) = num::zero<Velocity>();
            Axes<Acceleration> u_used = u_c;
            u_used(kTravel) = num::zero<Acceleration>();
            source.advance(used, u_used);
        } else {
            source.advance(r, u_c);
        }
        if (planned && !last) {
            plan_.advance(r.sample, a_r(kTravel));
        } else {
            plan_.follow(reference_.state().position(kTravel),
                         reference_.state().velocity(kTravel));
        }
        swing_observer_.set_command(u_c(kTravel));
        u = u_applied;
        return Status::kOk;
    }

    // Flags that describe the state (moving, correction phase), not what a step computed.
    static std::uint32_t state_flags(Phase phase)
    {
        if (phase == Phase::kIdle) return 0U;
        return phase == Phase::kCorrection ? (flag::kMoving | flag::kCorrection) : flag::kMoving;
    }

    Status readiness() const
    {
        if (!configured_) return Status::kNotConfigured;
        if (!is_reset_) return Status::kNotReset;
        return Status::kOk;
    }

    // Measurement check (step 0): theorem condition i and a physical rope.
    std::uint32_t check(const Measurement& y) const
    {
        const Position y_x = N::measured_x(y);
        const Position y_l = N::measured_l(y);
        const Angle y_theta = N::measured_theta(y);
        std::uint32_t faults = 0U;
        if (!num::isfinite(y_x) || !num::isfinite(y_l) || !num::isfinite(y_theta)) {
            faults |= fault::kNonFinite;
        }
        if (num::isfinite(y_l) &&
            !(y_l > num::zero<Position>() && y_l >= rope_min_ && y_l <= rope_max_)) {
            faults |= fault::kRopeLength;
        }
        if (num::isfinite(y_theta) && !(num::abs(y_theta) < swing_limit_)) {
            faults |= fault::kSwingAngle;
        }
        // IEEE: a huge finite x would overflow the observer; fixed point: the format bounds it
        // (the edge conversion refuses what does not fit).
        if constexpr (!num::fixed_v<Position>) {
            if (num::isfinite(y_x) && !(num::abs(y_x) <= lit<Position>(kTravelLimit))) {
                faults |= fault::kTravelPosition;
            }
        }
        return faults;
    }

    // Safe state: the trace shows the measurements, the untouched states and the state flags
    // (moving, correction phase); nothing computed.
    Status fail(std::uint32_t faults, const Measurement& y, const ReferenceSample<S>& held)
    {
        if (latched_faults_ == 0U) latched_faults_ = faults;
        Signals<S> s{};
        s.sample = held.sample;
        s.phase = held.phase;
        s.faults = faults;
        s.flags = state_flags(held.phase);
        s.y = y;
        s.reference = held.state;
        s.estimate = observer_.state();
        signals_ = s;
        return Status::kFault;
    }

    Axes<Voltage> saturate(const Axes<Voltage>& u_raw, std::uint32_t& flags) const
    {
        constexpr std::uint32_t kSaturated[2] = {flag::kSaturatedTravel, flag::kSaturatedHoist};
        Axes<Voltage> u = u_raw;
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

    // IEEE scalars only (fixed point refuses the mode), and only when built with it.
    static constexpr bool kWithEnhanced =
        !num::fixed_v<typename N::Position> && detail::kEnhancedModeBuilt;
    using R = typename N::Real;
    // The enhanced mode's state: a fixed-point or paper-only controller carries none of it.
    struct Nothing {};
    template <typename T>
    using EnhancedOnly = std::conditional_t<kWithEnhanced, T, Nothing>;

    LspbReference<S> reference_{};
    Observer<S> observer_{};
    EnhancedOnly<EnhancedConfig<S>> enhanced_config_{};
    EnhancedOnly<SwingObserver<R>> swing_observer_{};
    EnhancedOnly<ShapedPlan<R>> plan_{};
    EnhancedOnly<Axes<Force>> d_hat_{};
    EnhancedOnly<R> gravity_{};
    EnhancedOnly<R> inv_gravity_{};
    bool enhanced_{false};
    ComputedDisturbance<S> disturbance_{};
    Feedforward<S> feedforward_{};
    StateFeedback<S> feedback_{};
    SwingDamping<S> swing_{};
    Signals<S> signals_{};
    Axes<Voltage> u_max_{Axes<Voltage>::Zero()};
    typename N::Time ts_{};
    Position rope_min_{};
    Position rope_max_{};
    Angle swing_limit_{};
    std::uint32_t latched_faults_{0U};
    bool configured_{false};
    bool is_reset_{false};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_SERVO_CONTROLLER_HPP

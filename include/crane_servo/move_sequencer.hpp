// One move (a trip of docs/paper_readings.md): the LSPB trajectories of both axes over the motion
// phase j = 0 .. n_final - 1, then the t_p correction phase of n_correction samples
// (Steps 1-4 of Section IV-A), then idle. Sample-indexed: it knows nothing of time.
#ifndef CRANE_SERVO_MOVE_SEQUENCER_HPP
#define CRANE_SERVO_MOVE_SEQUENCER_HPP

#include <cstdint>

#include "crane_servo/axes.hpp"
#include "crane_servo/config.hpp"
#include "crane_servo/lspb.hpp"
#include "crane_servo/scalar_traits.hpp"
#include "crane_servo/status.hpp"

namespace crane_servo {

enum class HoistZone : std::uint8_t {
    kAccelerating = 0,  // hoist profile at the start of the move
    kDecelerating = 1,  // hoist profile ending at t_f
};

enum class Phase : std::uint8_t {
    kIdle = 0,        // holding the last reference
    kMotion = 1,      // t < t_f: trajectories and swing damping
    kCorrection = 2,  // t_f <= t < t_f + t_p
};

// The plan constants (fixed point) are a base: no storage for IEEE types.
template <typename S>
class MoveSequencer : private LspbAxesConstants<S> {
    using N = Numerics<S>;
    using Position = typename N::Position;
    using Velocity = typename N::Velocity;
    using Acceleration = typename N::Acceleration;
    using Time = typename N::Time;
    using InvTime = typename N::InvTime;

public:
    struct Limits {
        Axes<Acceleration> accel_max{Axes<Acceleration>::Zero()};
        Axes<Velocity> speed_max{Axes<Velocity>::Zero()};
        Position rope_min{};
        Position rope_max{};
        Time ts{};
        std::uint32_t n_final{};
        std::uint32_t n_correction{};
    };

    void configure(const Limits& limits)
    {
        using R = typename N::Real;
        const R half = detail::half_correction_time(limits.n_correction, num::to_real(limits.ts));
        PlanConstants plan{};
        if constexpr (Lspb<S>::kIntegerPlan) {
            for (int i = 0; i < 2; ++i) {
                plan.per_axis[i] =
                    lspb_constants<S>(limits.accel_max(i), limits.speed_max(i), limits.ts);
            }
        }
        configure(limits, half, num::from_real<InvTime>(R(1) / half), plan);
    }

    // The plan constants of both axes (travel, hoist): empty for IEEE types.
    using PlanConstants = LspbAxesConstants<S>;

    // With t_p/2, its reciprocal and the plan constants already derived (DerivedCoefficients).
    // Fixed point: the time does not fit the Time format, only its reciprocal is used.
    void configure(const Limits& limits, typename N::Real half_correction_time,
                   InvTime inv_half_correction_time, const PlanConstants& plan)
    {
        limits_ = limits;
        half_correction_time_ = half_correction_time;
        inv_half_correction_time_ = inv_half_correction_time;
        static_cast<PlanConstants&>(*this) = plan;
        reset();
    }

    void reset()
    {
        active_ = false;
        j_ = 0U;
    }

    // Plans both axes from the reference position `from` to `target`; the state is unchanged
    // unless the move is accepted.
    Status start(const Axes<Position>& from, const Axes<Position>& target, HoistZone zone)
    {
        if (active_) return Status::kBusy;
        if (!num::isfinite(target(kTravel)) || !num::isfinite(target(kHoist))) {
            return Status::kTargetNonFinite;
        }
        if (!(target(kHoist) >= limits_.rope_min && target(kHoist) <= limits_.rope_max)) {
            return Status::kRopeTarget;
        }
        Axes<Position> distance;
        if constexpr (num::fixed_v<Position>) {
            // Both ends fit the format, their difference need not (3.9 - -3.9): refuse it
            // rather than plan the saturated distance.
            for (int i = 0; i < 2; ++i) {
                const std::int64_t d = std::int64_t{target(i).raw()} - from(i).raw();
                if (d > fxp::detail::kFixedMax || d < fxp::detail::kFixedMin) {
                    return Status::kMoveFormat;
                }
                distance(i) = Position::from_raw_unchecked(static_cast<std::int32_t>(d));
            }
        } else {
            if (!(num::abs(target(kTravel)) <= lit<Position>(kTravelLimit))) {
                return Status::kTravelTarget;
            }
            distance = target - from;
        }
        Lspb<S> travel;
        Lspb<S> hoist;
        if (!plan(travel, distance, kTravel) || !plan(hoist, distance, kHoist)) {
            return Status::kProfileTooLong;
        }
        if constexpr (num::fixed_v<Position>) {
            // The planned acceleration is rounded into its format saturating: a value at the
            // edge of the format is one that did not fit (the reference would not land).
            const Acceleration amax = Acceleration::max();
            const Acceleration amin = Acceleration::lowest();
            if (travel.accel() == amax || travel.accel() == amin || hoist.accel() == amax ||
                hoist.accel() == amin) {
                return Status::kMoveFormat;
            }
        }
        if (zone == HoistZone::kDecelerating) {
            hoist.set_start(limits_.n_final - hoist.duration());
        }
        travel_ = travel;
        hoist_ = hoist;
        travel_target_ = target(kTravel);
        active_ = true;
        j_ = 0U;
        return Status::kOk;
    }

    bool active() const { return active_; }
    std::uint32_t sample() const { return j_; }

    Phase phase() const
    {
        if (!active_) return Phase::kIdle;
        return j_ < limits_.n_final ? Phase::kMotion : Phase::kCorrection;
    }

    // Trajectory accelerations a_r(j); 0 outside the profiles and when idle.
    Axes<Acceleration> acceleration() const
    {
        Axes<Acceleration> a_r = Axes<Acceleration>::Zero();
        if (active_) {
            a_r(kTravel) = travel_.acceleration(j_);
            a_r(kHoist) = hoist_.acceleration(j_);
        }
        return a_r;
    }

    // Steps 1-3 applied to the reference-model state before the step uses it: at t_f the
    // travel velocity becomes the one that reaches the target in t_p/2 (which removes the drift
    // swing damping put into the reference), at t_f + t_p/2 it becomes 0.
    AxesState<S> correct(const AxesState<S>& reference) const
    {
        AxesState<S> corrected = reference;
        if (!active_) return corrected;
        if (j_ == limits_.n_final) {
            corrected.velocity(kTravel) = num::div_by<Velocity>(
                Position(travel_target_ - reference.position(kTravel)), half_correction_time_,
                inv_half_correction_time_);
        } else if (j_ == limits_.n_final + limits_.n_correction / 2U) {
            corrected.velocity(kTravel) = num::zero<Velocity>();
        }
        return corrected;
    }

    // Ends the sample; the move is done after n_final + n_correction samples (Step 4). The
    // index keeps counting while idle (docs/algorithm.md), saturating at 2^32 - 1.
    void advance()
    {
        if (j_ != kMaxSample) ++j_;
        if (active_ && j_ == limits_.n_final + limits_.n_correction) active_ = false;
    }

    static constexpr std::uint32_t kMaxSample = 0xFFFFFFFFU;
    std::uint32_t n_final() const { return limits_.n_final; }
    std::uint32_t n_correction() const { return limits_.n_correction; }
    Position travel_target() const { return travel_target_; }

    const Lspb<S>& travel_profile() const { return travel_; }
    const Lspb<S>& hoist_profile() const { return hoist_; }

private:
    bool plan(Lspb<S>& profile, const Axes<Position>& distance, int axis) const
    {
        if constexpr (Lspb<S>::kIntegerPlan) {
            return profile.plan(distance(axis), this->per_axis[axis], limits_.n_final);
        } else {
            return profile.plan(distance(axis), limits_.accel_max(axis), limits_.speed_max(axis),
                                limits_.ts, limits_.n_final);
        }
    }

    Limits limits_{};
    typename N::Real half_correction_time_{};  // used by IEEE types (a / t)
    InvTime inv_half_correction_time_{};       // used by fixed point (a * (1/t))
    Lspb<S> travel_{};
    Lspb<S> hoist_{};
    Position travel_target_{};
    std::uint32_t j_{0U};
    bool active_{false};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_MOVE_SEQUENCER_HPP

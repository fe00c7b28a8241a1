// Sample-exact LSPB (linear segment with parabolic blends, DESIGN.md section 2): N_b samples
// of +a, N_c samples of 0, N_b samples of -a. The reference model's forward-Euler double
// integration of this acceleration lands exactly on the distance D with zero velocity,
// because D = a N_b (N_b + N_c) Ts^2 (docs/algorithm.md "A move").
#ifndef CRANE_SERVO_LSPB_HPP
#define CRANE_SERVO_LSPB_HPP

#include <cstdint>

#include "crane_servo/numerics.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class Lspb {
    using N = Numerics<S>;
    using Acceleration = typename N::Acceleration;

public:
    // Plans a profile over `distance` within the limits. Returns false (and leaves the profile
    // unchanged) if it would take more than `max_samples` samples. Planned in N::Real (S for
    // IEEE types, double on the exact values for fixed point: once per move, not per step).
    bool plan(typename N::Position distance_q, Acceleration accel_max_q,
              typename N::Velocity speed_max_q, typename N::Time ts_q, std::uint32_t max_samples)
    {
        using R = typename N::Real;
        using T = ScalarTraits<R>;
        const R distance = num::to_real(distance_q);
        const R accel_max = num::to_real(accel_max_q);
        const R speed_max = num::to_real(speed_max_q);
        const R ts = num::to_real(ts_q);
        const R magnitude = T::abs(distance);

        std::uint32_t n_b = num::ceil_count<typename N::Position>(speed_max / (accel_max * ts));
        if (n_b < 1U) n_b = 1U;
        const std::uint32_t n_total = num::ceil_count<typename N::Position>(magnitude / (speed_max * ts));
        const std::uint32_t n_c = n_total > n_b ? n_total - n_b : 0U;
        if (n_c == 0U) {
            // Triangular profile: the speed limit is never reached.
            n_b = num::ceil_count<typename N::Position>(T::sqrt(magnitude / (accel_max * ts * ts)));
            if (n_b < 1U) n_b = 1U;
        }
        // 64-bit: ceil_count() saturates at 2^31 - 1, so this cannot overflow.
        const std::uint64_t duration = 2U * std::uint64_t{n_b} + n_c;
        if (duration > max_samples) {
            return false;
        }
        n_blend_ = n_b;
        n_cruise_ = n_c;
        start_ = 0U;
        // a = D / (N_b (N_b + N_c) Ts^2), divided in two stages to keep the magnitudes small
        // (a fixed-point S cannot hold N_b (N_b + N_c)).
        accel_ = num::from_real<Acceleration>(distance / (T::from_count(n_b) * ts) /
                                               (T::from_count(n_b + n_c) * ts));
        return true;
    }

    // Moves the profile so that it begins at sample `start` (hoist decelerating zone).
    void set_start(std::uint32_t start) { start_ = start; }

    // Trajectory acceleration a_r(j) (0 before and after the profile).
    Acceleration acceleration(std::uint32_t j) const
    {
        if (j < start_) return num::zero<Acceleration>();
        const std::uint32_t k = j - start_;
        if (k < n_blend_) return accel_;
        if (k < n_blend_ + n_cruise_) return num::zero<Acceleration>();
        if (k < duration()) return -accel_;
        return num::zero<Acceleration>();
    }

    std::uint32_t blend_samples() const { return n_blend_; }
    std::uint32_t cruise_samples() const { return n_cruise_; }
    std::uint32_t duration() const { return 2U * n_blend_ + n_cruise_; }
    std::uint32_t start() const { return start_; }
    Acceleration accel() const { return accel_; }

private:
    std::uint32_t n_blend_{0U};
    std::uint32_t n_cruise_{0U};
    std::uint32_t start_{0U};
    Acceleration accel_{num::zero<Acceleration>()};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_LSPB_HPP

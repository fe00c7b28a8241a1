// Sample-exact LSPB (linear segment with parabolic blends, DESIGN.md section 2): N_b samples
// of +a, N_c samples of 0, N_b samples of -a. The reference model's forward-Euler double
// integration of this acceleration lands exactly on the distance D with zero velocity,
// because D = a N_b (N_b + N_c) Ts^2 (docs/algorithm.md "A move").
#ifndef CRANE_SERVO_LSPB_HPP
#define CRANE_SERVO_LSPB_HPP

#include <cstdint>

#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

template <typename S>
class Lspb {
public:
    // Plans a profile over `distance` within the limits. Returns false (and leaves the profile
    // unchanged) if it would take more than `max_samples` samples.
    bool plan(S distance, S accel_max, S speed_max, S ts, std::uint32_t max_samples)
    {
        using T = ScalarTraits<S>;
        const S magnitude = T::abs(distance);

        std::uint32_t n_b = T::ceil_count(speed_max / (accel_max * ts));
        if (n_b < 1U) n_b = 1U;
        const std::uint32_t n_total = T::ceil_count(magnitude / (speed_max * ts));
        const std::uint32_t n_c = n_total > n_b ? n_total - n_b : 0U;
        if (n_c == 0U) {
            // Triangular profile: the speed limit is never reached.
            n_b = T::ceil_count(T::sqrt(magnitude / (accel_max * ts * ts)));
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
        accel_ = distance / (T::from_count(n_b) * ts) / (T::from_count(n_b + n_c) * ts);
        return true;
    }

    // Moves the profile so that it begins at sample `start` (hoist decelerating zone).
    void set_start(std::uint32_t start) { start_ = start; }

    // Trajectory acceleration a_r(j) (0 before and after the profile).
    S acceleration(std::uint32_t j) const
    {
        if (j < start_) return lit<S>(0.0);
        const std::uint32_t k = j - start_;
        if (k < n_blend_) return accel_;
        if (k < n_blend_ + n_cruise_) return lit<S>(0.0);
        if (k < duration()) return -accel_;
        return lit<S>(0.0);
    }

    std::uint32_t blend_samples() const { return n_blend_; }
    std::uint32_t cruise_samples() const { return n_cruise_; }
    std::uint32_t duration() const { return 2U * n_blend_ + n_cruise_; }
    std::uint32_t start() const { return start_; }
    S accel() const { return accel_; }

private:
    std::uint32_t n_blend_{0U};
    std::uint32_t n_cruise_{0U};
    std::uint32_t start_{0U};
    S accel_{lit<S>(0.0)};
};

}  // namespace crane_servo

#endif  // CRANE_SERVO_LSPB_HPP

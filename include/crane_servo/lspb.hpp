// Sample-exact LSPB (linear segment with parabolic blends, docs/paper_readings.md): N_b samples
// of +a, N_c samples of 0, N_b samples of -a. The reference model's forward-Euler double
// integration of this acceleration lands exactly on the distance D with zero velocity,
// because D = a N_b (N_b + N_c) Ts^2 (docs/algorithm.md "A move").
//
// IEEE types plan in S (plan(distance, accel_max, speed_max, ts, max_samples)). Fixed point
// plans in integers only (no float or double at start_move, so a core without an FPU links no
// soft-float for it): what depends on the limits alone is derived once in double at
// configuration time (LspbConstants, a constant expression: the firmware derives it at compile
// time), and a move costs a few 32x32->64 products, one integer square root and one 64-bit
// division. The counts are those of the double formulas on the same stored values (the
// tolerance of ceil folded into the constants), `a` is within 1 LSB of the double value.
#ifndef CRANE_SERVO_LSPB_HPP
#define CRANE_SERVO_LSPB_HPP

#include <cstdint>

#include "crane_servo/numerics.hpp"
#include "crane_servo/scalar_traits.hpp"

namespace crane_servo {

namespace lspb {

// A positive configuration constant as mantissa * 2^-shift, mantissa in [2^31, 2^32) (0: the
// value 0). 32 significant bits: relative error <= 2^-32.
struct Scaled {
    std::uint32_t mantissa{0U};
    int shift{0};
};

constexpr Scaled scaled(double v)
{
    Scaled s{};
    if (!(v > 0.0) || !(v < 1e300)) return s;  // 0, negative, NaN, inf: 0 (not a valid limit)
    int shift = 0;
    while (v >= 4294967296.0) {  // exact power-of-two scaling
        v *= 0.5;
        --shift;
    }
    while (v < 2147483648.0) {
        v *= 2.0;
        ++shift;
    }
    std::uint64_t m = static_cast<std::uint64_t>(v);
    if (v - static_cast<double>(m) >= 0.5) ++m;
    if (m == (std::uint64_t{1} << 32)) {
        m >>= 1;
        --shift;
    }
    s.mantissa = static_cast<std::uint32_t>(m);
    s.shift = shift;
    return s;
}

constexpr std::uint32_t kMaxCount = 0x7FFFFFFFU;

// min(ceil(n k), cap) for cap < 2^63.
constexpr std::uint64_t ceil_scaled(std::uint32_t n, Scaled k, std::uint64_t cap)
{
    const std::uint64_t p = std::uint64_t{n} * k.mantissa;  // < 2^64, exact
    if (p == 0U) return 0U;
    if (k.shift >= 64) return 1U <= cap ? 1U : cap;  // 0 < n k < 1
    if (k.shift >= 0) {
        const std::uint64_t q = (p >> k.shift) +
                                ((p & ((std::uint64_t{1} << k.shift) - 1U)) != 0U ? 1U : 0U);
        return q < cap ? q : cap;
    }
    const int up = -k.shift;
    if (up >= 63 || p > (cap >> up)) return cap;
    return p << up;
}

// The same ceil with a relative tolerance as the double plan (ceil_count of numerics.hpp,
// 1e-6 for fixed point), in a constant expression: ceil(x - 1e-6 x), saturated at 2^31 - 1.
constexpr double kCountTolerance = 1e-6;
constexpr std::uint32_t ceil_count(double x)
{
    if (!(x > 0.0)) return 0U;
    const double shrunk = x - kCountTolerance * x;
    if (!(shrunk < static_cast<double>(kMaxCount))) return kMaxCount;
    const std::uint32_t t = static_cast<std::uint32_t>(shrunk);  // truncation, shrunk >= 0
    return static_cast<double>(t) < shrunk ? t + 1U : t;        // == std::ceil(shrunk)
}

// ceil(sqrt(m)) for m <= 2^62 (so the result is <= 2^31).
constexpr std::uint64_t ceil_sqrt(std::uint64_t m)
{
    const std::uint64_t r = fxp::detail::isqrt_round(m);  // nearest
    return r * r < m ? r + 1U : r;
}

// round(p 2^-shift / w) (ties up), w in (0, 2^62], p < 2^64; saturated at cap < 2^63.
constexpr std::uint64_t round_scaled_quotient(std::uint64_t p, int shift, std::uint64_t w,
                                              std::uint64_t cap)
{
    if (shift >= 0) {
        if (shift >= 64 || w > (~std::uint64_t{0} >> shift)) return 0U;  // divisor > 2^64 > 2p
        const std::uint64_t d = w << shift;
        const std::uint64_t q = p / d;
        const std::uint64_t r = p - q * d;
        const std::uint64_t rounded = q + (r >= d - r ? 1U : 0U);
        return rounded < cap ? rounded : cap;
    }
    // p 2^up / w: the quotient, then `up` more bits by restoring long division (r < w <= 2^62).
    std::uint64_t q = p / w;
    std::uint64_t r = p - q * w;
    for (int i = 0; i < -shift; ++i) {
        if (q > cap) return cap;
        q <<= 1;
        r <<= 1;
        if (r >= w) {
            r -= w;
            q |= 1U;
        }
    }
    q += r >= w - r ? 1U : 0U;
    return q < cap ? q : cap;
}

}  // namespace lspb

// What a fixed-point plan derives from the limits of one axis (configuration time). Empty for
// IEEE types, which plan from the limits themselves.
template <typename S, bool Fixed = num::fixed_v<typename Numerics<S>::Position>>
struct LspbConstants {};

template <typename S>
struct LspbConstants<S, true> {
    std::uint32_t blend_samples{1U};  // N_b = max(ceil(speed_max / (accel_max Ts)), 1)
    lspb::Scaled cruise{};   // (1 - tol) / (speed_max Ts) per LSB of D: N_total = ceil(|D| k)
    lspb::Scaled blend2{};   // (1 - tol)^2 / (accel_max Ts^2) per LSB of D: N_b^2 of a triangle
    lspb::Scaled accel{};    // 1 / Ts^2 in LSB of Acceleration per LSB of D
};

// The constants of both axes as the controller keeps them: `per_axis[2]` for fixed point, an
// empty type for IEEE types (kept as a base class, so that it takes no storage and the IEEE
// builds' layouts stay as they were).
template <typename S, bool Fixed = num::fixed_v<typename Numerics<S>::Position>>
struct LspbAxesConstants {};

template <typename S>
struct LspbAxesConstants<S, true> {
    LspbConstants<S> per_axis[2]{};  // travel, hoist
};

// The constants of one axis, in double from the exact values held (a constant expression).
template <typename S>
constexpr LspbConstants<S> lspb_constants(typename Numerics<S>::Acceleration accel_max_q,
                                          typename Numerics<S>::Velocity speed_max_q,
                                          typename Numerics<S>::Time ts_q)
{
    LspbConstants<S> k{};
    if constexpr (num::fixed_v<typename Numerics<S>::Position>) {
        using N = Numerics<S>;
        const double accel_max = num::to_real(accel_max_q);
        const double speed_max = num::to_real(speed_max_q);
        const double ts = num::to_real(ts_q);
        if (!(accel_max > 0.0 && speed_max > 0.0 && ts > 0.0)) return k;  // not a valid limit
        // The formula of the double plan (Lspb::plan below for IEEE types), the same rounding.
        const std::uint32_t n_b = lspb::ceil_count(speed_max / (accel_max * ts));
        k.blend_samples = n_b < 1U ? 1U : n_b;
        const double per_lsb = 1.0 / fxp::detail::pow2(N::Position::frac_bits);
        const double keep = 1.0 - lspb::kCountTolerance;
        k.cruise = lspb::scaled(keep / (speed_max * ts) * per_lsb);
        k.blend2 = lspb::scaled(keep * keep / (accel_max * ts * ts) * per_lsb);
        k.accel = lspb::scaled(fxp::detail::pow2(N::Acceleration::frac_bits) / (ts * ts) * per_lsb);
    } else {
        (void)accel_max_q;
        (void)speed_max_q;
        (void)ts_q;
    }
    return k;
}

template <typename S>
class Lspb {
    using N = Numerics<S>;
    using Acceleration = typename N::Acceleration;

public:
    // Whether plan() takes LspbConstants (fixed point) rather than the limits.
    static constexpr bool kIntegerPlan = num::fixed_v<typename N::Position>;

    // Plans a profile over `distance` within the limits. Returns false (and leaves the profile
    // unchanged) if it would take more than `max_samples` samples. IEEE types plan in S; fixed
    // point derives LspbConstants (double) and plans from them (integers).
    bool plan(typename N::Position distance_q, Acceleration accel_max_q,
              typename N::Velocity speed_max_q, typename N::Time ts_q, std::uint32_t max_samples)
    {
        if constexpr (kIntegerPlan) {
            return plan(distance_q, lspb_constants<S>(accel_max_q, speed_max_q, ts_q), max_samples);
        } else {
            using R = typename N::Real;
            using T = ScalarTraits<R>;
            const R distance = num::to_real(distance_q);
            const R accel_max = num::to_real(accel_max_q);
            const R speed_max = num::to_real(speed_max_q);
            const R ts = num::to_real(ts_q);
            const R magnitude = T::abs(distance);

            std::uint32_t n_b = num::ceil_count<typename N::Position>(speed_max / (accel_max * ts));
            if (n_b < 1U) n_b = 1U;
            const std::uint32_t n_total =
                num::ceil_count<typename N::Position>(magnitude / (speed_max * ts));
            const std::uint32_t n_c = n_total > n_b ? n_total - n_b : 0U;
            if (n_c == 0U) {
                // Triangular profile: the speed limit is never reached.
                n_b = num::ceil_count<typename N::Position>(
                    T::sqrt(magnitude / (accel_max * ts * ts)));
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
            // a = D / (N_b (N_b + N_c) Ts^2), divided in two stages to keep the magnitudes
            // small.
            accel_ = num::from_real<Acceleration>(distance / (T::from_count(n_b) * ts) /
                                                   (T::from_count(n_b + n_c) * ts));
            return true;
        }
    }

    // Fixed point: the plan from the axis constants, integer arithmetic only. The formulas of
    // docs/algorithm.md "A move" on the stored |D|: N_total = ceil(|D| (1 - tol) / (speed_max
    // Ts)), the triangle's N_b = ceil(sqrt(|D| / (accel_max Ts^2)) (1 - tol)), i.e. the least
    // n with n^2 >= |D| (1 - tol)^2 / (accel_max Ts^2), and a = D / (N_b (N_b + N_c) Ts^2)
    // rounded once (ties away from zero, saturating like Fixed(double)).
    template <bool I = kIntegerPlan, std::enable_if_t<I, int> = 0>
    bool plan(typename N::Position distance_q, const LspbConstants<S>& k,
              std::uint32_t max_samples)
    {
        const std::uint32_t magnitude = fxp::detail::magnitude(distance_q.raw());
        std::uint32_t n_b = k.blend_samples;
        const std::uint32_t n_total =
            static_cast<std::uint32_t>(lspb::ceil_scaled(magnitude, k.cruise, lspb::kMaxCount));
        const std::uint32_t n_c = n_total > n_b ? n_total - n_b : 0U;
        if (n_c == 0U) {
            // Triangular profile: the speed limit is never reached.
            constexpr std::uint64_t kSquareCap = std::uint64_t{1} << 62;
            const std::uint64_t root =
                lspb::ceil_sqrt(lspb::ceil_scaled(magnitude, k.blend2, kSquareCap));
            n_b = root > lspb::kMaxCount ? lspb::kMaxCount : static_cast<std::uint32_t>(root);
            if (n_b < 1U) n_b = 1U;
        }
        const std::uint64_t duration = 2U * std::uint64_t{n_b} + n_c;
        if (duration > max_samples) {
            return false;
        }
        n_blend_ = n_b;
        n_cruise_ = n_c;
        start_ = 0U;
        // N_b (N_b + N_c) <= duration^2 / 2 < 2^61 (max_samples < 2^31).
        const std::uint64_t w = std::uint64_t{n_b} * (std::uint64_t{n_b} + n_c);
        const std::uint64_t a = lspb::round_scaled_quotient(
            std::uint64_t{magnitude} * k.accel.mantissa, k.accel.shift, w,
            std::uint64_t{fxp::detail::kFixedMax} + 1U);
        accel_ = Acceleration::from_raw_unchecked(
            fxp::detail::saturate_signed_mag(a, distance_q.raw() < 0));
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

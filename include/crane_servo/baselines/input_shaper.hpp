// ZV and ZVD input shapers (Singer-Seering) on the sample grid, for the travel reference.
//
// A shaper is a few impulses A_i at sample delays n_i (weights sum to 1). Convolved with the
// reference acceleration it leaves no residual vibration of a linear pendulum at the design
// frequency w: sum_i A_i z^n_i = 0 at z = exp(j w Ts). The continuous ZV's second impulse
// sits at half a period, rarely a whole number of samples, so the discrete ZV splits it over
// the samples m = floor(pi / (w Ts)) and m + 1 and solves for the three weights that put the
// zero exactly at exp(j w Ts) (zero residual to rounding for the zero-order-held reference).
// ZVD is ZV convolved with itself (a double zero). Same rules as the Python design
// (python/crane_servo/controller/baselines/shaping.py). IEEE scalars only.
#ifndef CRANE_SERVO_BASELINES_INPUT_SHAPER_HPP
#define CRANE_SERVO_BASELINES_INPUT_SHAPER_HPP

#include <cmath>
#include <cstdint>
#include <type_traits>

namespace crane_servo {
namespace baselines {

enum class ShaperKind : std::int32_t { kZv = 0, kZvd = 1 };

template <typename S>
struct Shaper {
    static_assert(std::is_floating_point<S>::value, "baselines run in float or double");
    static constexpr int kMaxImpulses = 6;  // ZVD of a three-impulse ZV
    std::int32_t delay[kMaxImpulses]{};
    S weight[kMaxImpulses]{};
    int count{0};

    std::int32_t span() const { return count > 0 ? delay[count - 1] : 0; }
};

namespace detail {

template <typename S>
constexpr S kPi = S(3.14159265358979323846);

// Half the period of the mode in samples, pi / (w Ts); false if the mode is too fast for the
// sampling (fewer than 4 samples a period) or an input is not positive and finite.
template <typename S>
bool half_period(S omega, S ts, S& half)
{
    if (!(std::isfinite(omega) && std::isfinite(ts) && omega > S(0) && ts > S(0))) return false;
    const S phi = omega * ts;
    if (!(phi < kPi<S> / S(2))) return false;
    half = kPi<S> / phi;
    return half < S(1e6);  // a delay must fit the reference's sample counts
}

template <typename S>
bool whole(S half)
{
    return std::fabs(half - std::round(half)) <= S(1e-12) * half;
}

}  // namespace detail

// Span (last delay) of the shaper of a mode, without its weights; -1 if refused.
template <typename S>
std::int32_t shaper_span(ShaperKind kind, S omega, S ts)
{
    S half{};
    if (!detail::half_period(omega, ts, half)) return -1;
    const auto m = static_cast<std::int32_t>(std::floor(half));
    const std::int32_t zv = detail::whole(half) ? static_cast<std::int32_t>(std::round(half))
                                                : m + 1;
    return kind == ShaperKind::kZv ? zv : 2 * zv;
}

// Discrete ZV of an undamped mode of omega [rad/s]; false (out untouched) if refused.
template <typename S>
bool design_zv(S omega, S ts, Shaper<S>& out)
{
    S half{};
    if (!detail::half_period(omega, ts, half)) return false;
    if (detail::whole(half)) {
        out = Shaper<S>{};
        out.delay[1] = static_cast<std::int32_t>(std::round(half));
        out.weight[0] = out.weight[1] = S(0.5);
        out.count = 2;
        return true;
    }
    const S phi = omega * ts;
    const auto m = static_cast<std::int32_t>(std::floor(half));
    // A0 + A1 z^m + A2 z^(m+1) = 0 (real and imaginary parts), A0 + A1 + A2 = 1: with
    // c = cos, s = sin, the imaginary row gives A1 s_m = -A2 s_m1, the rest by substitution.
    const S cm = std::cos(S(m) * phi);
    const S sm = std::sin(S(m) * phi);
    const S cm1 = std::cos(S(m + 1) * phi);
    const S sm1 = std::sin(S(m + 1) * phi);
    // unknowns A1, A2 from: A1 (cm - 1) + A2 (cm1 - 1) = -1 and A1 sm + A2 sm1 = 0
    const S det = (cm - S(1)) * sm1 - (cm1 - S(1)) * sm;
    if (!(std::fabs(det) > S(0))) return false;
    const S a1 = -sm1 / det;
    const S a2 = sm / det;
    out = Shaper<S>{};
    out.delay[1] = m;
    out.delay[2] = m + 1;
    out.weight[0] = S(1) - a1 - a2;
    out.weight[1] = a1;
    out.weight[2] = a2;
    out.count = 3;
    return true;
}

// ZV convolved with itself; false if refused.
template <typename S>
bool design_zvd(S omega, S ts, Shaper<S>& out)
{
    Shaper<S> zv{};
    if (!design_zv(omega, ts, zv)) return false;
    Shaper<S> r{};
    for (int i = 0; i < zv.count; ++i) {
        for (int j = 0; j < zv.count; ++j) {
            const std::int32_t d = zv.delay[i] + zv.delay[j];
            int k = 0;
            while (k < r.count && r.delay[k] != d) ++k;
            if (k == r.count) {
                r.delay[k] = d;
                r.weight[k] = S(0);
                ++r.count;
            }
            r.weight[k] += zv.weight[i] * zv.weight[j];
        }
    }
    // increasing delays (insertion sort of at most six)
    for (int i = 1; i < r.count; ++i) {
        for (int j = i; j > 0 && r.delay[j - 1] > r.delay[j]; --j) {
            const std::int32_t d = r.delay[j];
            r.delay[j] = r.delay[j - 1];
            r.delay[j - 1] = d;
            const S w = r.weight[j];
            r.weight[j] = r.weight[j - 1];
            r.weight[j - 1] = w;
        }
    }
    out = r;
    return true;
}

// Shaper of a pendulum of length rope [m]: w = sqrt(g / l); false if refused.
template <typename S>
bool design_shaper(ShaperKind kind, S rope, S gravity, S ts, Shaper<S>& out)
{
    if (!(std::isfinite(rope) && rope > S(0) && std::isfinite(gravity) && gravity > S(0))) {
        return false;
    }
    const S omega = std::sqrt(gravity / rope);
    return kind == ShaperKind::kZv ? design_zv(omega, ts, out) : design_zvd(omega, ts, out);
}

}  // namespace baselines
}  // namespace crane_servo

#endif  // CRANE_SERVO_BASELINES_INPUT_SHAPER_HPP

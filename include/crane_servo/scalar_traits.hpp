// The one point where crane_servo touches scalar math. Every algorithm header does its
// arithmetic with + - * / and comparisons on S, and everything else through ScalarTraits<S>,
// so that a fixed-point type is dropped in by specialising this template for it.
#ifndef CRANE_SERVO_SCALAR_TRAITS_HPP
#define CRANE_SERVO_SCALAR_TRAITS_HPP

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace crane_servo {

// Primary template: deliberately undefined, so an unsupported scalar fails at compile time.
template <typename S>
struct ScalarTraits;

namespace detail {

// Shared implementation for the IEEE types; Tolerance is the relative slack of ceil_count().
template <typename F>
struct FloatingScalarTraits {
    static_assert(std::is_floating_point<F>::value, "IEEE floating-point type expected");

    static constexpr F from_double(double value) { return static_cast<F>(value); }
    static constexpr F from_count(std::uint32_t n) { return static_cast<F>(n); }
    static constexpr double to_double(F value) { return static_cast<double>(value); }

    static F sqrt(F x) { return std::sqrt(x); }
    static F sin(F x) { return std::sin(x); }
    static F cos(F x) { return std::cos(x); }
    static F abs(F x) { return std::fabs(x); }
    static constexpr bool isfinite(F x) { return std::isfinite(x); }

    // ceil(x) for x >= 0, with a relative tolerance so that a ratio that is an integer in exact
    // arithmetic (0.09 / (0.0225 * 0.01) = 400) is not pushed to the next integer by rounding.
    // Saturates at kMaxCount; negative or NaN input gives 0.
    static std::uint32_t ceil_count(F x, F relative_tolerance)
    {
        if (!(x > F(0))) {
            return 0U;
        }
        const F shrunk = x - relative_tolerance * x;
        if (!(shrunk < static_cast<F>(kMaxCount))) {
            return kMaxCount;
        }
        return static_cast<std::uint32_t>(std::ceil(shrunk));
    }

    static constexpr std::uint32_t kMaxCount = 0x7FFFFFFFU;
};

}  // namespace detail

template <>
struct ScalarTraits<double> : detail::FloatingScalarTraits<double> {
    // docs/algorithm.md: ceil with a relative tolerance of 1e-9.
    static std::uint32_t ceil_count(double x) { return FloatingScalarTraits::ceil_count(x, 1e-9); }
};

template <>
struct ScalarTraits<float> : detail::FloatingScalarTraits<float> {
    // 1e-9 is below float resolution. 1e-4 also absorbs the drift a float reference position
    // accumulates over a move (~3e-5 of a 0.45 m trip), which would otherwise add a cruise
    // sample and push a profile that fits exactly out of n_final.
    static std::uint32_t ceil_count(float x) { return FloatingScalarTraits::ceil_count(x, 1e-4F); }
};

// Shorthand for a literal in the scalar type: lit<S>(0.5).
template <typename S>
constexpr S lit(double value)
{
    return ScalarTraits<S>::from_double(value);
}

}  // namespace crane_servo

#endif  // CRANE_SERVO_SCALAR_TRAITS_HPP

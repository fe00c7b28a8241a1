/*
 * crane_servo fixed-point math: sin, cos, sqrt for Fixed<F> in integer arithmetic only.
 * Included by fixed_point.hpp (include that one). Error bounds: see fixed_point.hpp.
 *
 * sin/cos: x (radians, Fixed<F>) -> t = round(x / (2 pi) * 2^33) (64-bit, two 32x32->64
 * multiplies by 2^34 / (2 pi) held to 64 bits), folded to the nearest quadrant q so that the
 * remainder z (in quarter turns, Q31) has |z| <= 1/2, i.e. |angle| <= pi/4; then
 * S(z) = sin(pi/2 z) = z (1 + p(z^2)) (Taylor to degree 11, p in Q31) and C(z) = cos(pi/2 z)
 * (Taylor to degree 12, Q30 coefficients), Horner with z^2 in Q31; one final rounding to Q30.
 * No tables.
 */
#ifndef CRANE_SERVO_FIXED_POINT_HPP
/* Included on its own: take the whole of fixed_point.hpp, which includes this file again at the
 * point where the core type is complete and before the parts that use the math. */
#include "crane_servo/fixed_point.hpp"
#elif !defined(CRANE_SERVO_FIXED_POINT_MATH_HPP)
#define CRANE_SERVO_FIXED_POINT_MATH_HPP

#include <cstdint>

namespace crane_servo {
namespace fxp {
namespace detail {

/* round(a * b / 2^31), ties upward (one add before the shift: the cheapest rounding on a
 * Cortex-M; an exact tie, low 31 bits of the product 2^30, is rare and its 2^-31 difference from
 * ties-away is far below the polynomial error bound); callers keep the result in int32 range. */
constexpr std::int32_t mul_q31(std::int32_t a, std::int32_t b) noexcept {
    return static_cast<std::int32_t>((static_cast<std::int64_t>(a) * b + (std::int64_t{1} << 30)) >> 31);
}

/* Angle of x = a / 2^F radians in units of 2^-33 turn: round(x * 2^33 / (2 pi)), as int64.
 * 2^34 / (2 pi) = kHi + kLo / 2^32 is used with 64 significant bits (two 32x32 multiplies), so
 * the reduction error stays ~2^-64 relative even for large |x|. */
template <int F>
constexpr std::int64_t angle_units(std::int32_t a) noexcept {
    constexpr std::int64_t k_hi = 2734261102; /* floor(2^34 / (2 pi)) */
    constexpr std::int64_t k_lo = 1313084714; /* round(frac(2^34 / (2 pi)) * 2^32) */
    const std::int64_t hi = static_cast<std::int64_t>(a) * k_hi;        /* |hi| < 2^62.4 */
    const std::int64_t lo = (static_cast<std::int64_t>(a) * k_lo) >> 32; /* floor, |lo| < 2^31 */
    /* hi + lo = floor(a * k * 2^32) / 2^32 with k = x-scale 2^34 / (2 pi): the dropped fraction
     * is in [0, 1), so floor((hi + lo + 2^F) / 2^(F+1)) is the value rounded to nearest
     * (half up; an exact tie is impossible), in units of 2^-33 turn. */
    return (hi + lo + (std::int64_t{1} << F)) >> (F + 1);
}

/* sin(pi/2 z), z in Q31 with |z| <= 1/2, z2 = z^2 in Q31; result Q30.
 * sin(pi/2 z) = z (1 + p(z2)), p(z2) = (pi/2 - 1) - (pi/2)^3/3! z2 + ... in Q31 (|p| < 0.6). */
constexpr std::int32_t sin_quarter_poly(std::int32_t z, std::int32_t z2) noexcept {
    std::int32_t p = -7728;               /*  -(pi/2)^11 / 11! */
    p = 344545 + mul_q31(p, z2);          /*   (pi/2)^9  / 9!  */
    p = -10053990 + mul_q31(p, z2);       /*  -(pi/2)^7  / 7!  */
    p = 171138612 + mul_q31(p, z2);       /*   (pi/2)^5  / 5!  */
    p = -1387197337 + mul_q31(p, z2);     /*  -(pi/2)^3  / 3!  */
    p = 1225775778 + mul_q31(p, z2);      /*    pi/2 - 1       */
    /* z * (1 + p) in Q62, rounded once to Q30. |.| < 2^62. */
    const std::int64_t zz = static_cast<std::int64_t>(z);
    return static_cast<std::int32_t>(round_shift_right(zz * (std::int64_t{1} << 31) + zz * p, 32));
}

/* cos(pi/2 z), z2 = z^2 in Q31 with z2 <= 1/4; result Q30. Coefficients Q30. */
constexpr std::int32_t cos_quarter_poly(std::int32_t z2) noexcept {
    std::int32_t p = 506;                 /*   (pi/2)^12 / 12! */
    p = -27060 + mul_q31(p, z2);          /*  -(pi/2)^10 / 10! */
    p = 987048 + mul_q31(p, z2);          /*   (pi/2)^8  / 8!  */
    p = -22401992 + mul_q31(p, z2);       /*  -(pi/2)^6  / 6!  */
    p = 272375560 + mul_q31(p, z2);       /*   (pi/2)^4  / 4!  */
    p = -1324675879 + mul_q31(p, z2);     /*  -(pi/2)^2  / 2!  */
    return 1073741824 + mul_q31(p, z2);   /*   1               */
}

struct SinCosQ30 {
    std::int32_t sin;
    std::int32_t cos;
};

/* Quadrant folding of an angle t (units 2^-33 turn, so a quarter turn is 2^31);
 * which == 0: sin only, 1: cos only, 2: both. */
constexpr SinCosQ30 sincos_q30(std::int64_t t, int which) noexcept {
    const std::int64_t n = (t + (std::int64_t{1} << 30)) >> 31; /* nearest quarter turn */
    const std::uint32_t q = static_cast<std::uint32_t>(n) & 3u;  /* n mod 4 (defined) */
    const std::int32_t z = static_cast<std::int32_t>(t - n * (std::int64_t{1} << 31)); /* Q31 */
    const std::int32_t z2 = mul_q31(z, z);
    const bool odd = (q & 1u) != 0u;
    const bool need_s = which == 2 || ((which == 0) != odd);
    const bool need_c = which == 2 || ((which == 0) == odd);
    const std::int32_t s = need_s ? sin_quarter_poly(z, z2) : 0;
    const std::int32_t c = need_c ? cos_quarter_poly(z2) : 0;
    switch (q) {
    case 0u: return SinCosQ30{s, c};
    case 1u: return SinCosQ30{c, -s};
    case 2u: return SinCosQ30{-s, -c};
    default: return SinCosQ30{-c, s};
    }
}

/* floor(sqrt(n)) rounded to nearest (no ties possible for integers). */
constexpr std::uint64_t isqrt_round(std::uint64_t n) noexcept {
    if (n == 0u) {
        return 0u;
    }
#if defined(__GNUC__)
    int top = 63 - __builtin_clzll(n);
#else
    int top = 63;
    while (((n >> top) & 1u) == 0u) {
        --top;
    }
#endif
    std::uint64_t bit = std::uint64_t{1} << (top & ~1);
    std::uint64_t res = 0u;
    while (bit != 0u) {
        if (n >= res + bit) {
            n -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    /* n is now the remainder x - res^2; round up iff x >= (res + 1/2)^2, i.e. n > res. */
    return n > res ? res + 1u : res;
}

} // namespace detail

/* sin(x) in format Out (x in radians). */
template <int Out, int F>
constexpr Fixed<Out> sin_to(Fixed<F> x) noexcept {
    const detail::SinCosQ30 r = detail::sincos_q30(detail::angle_units<F>(x.raw()), 0);
    return fixed_cast<Out>(Fixed<30>::from_raw_unchecked(r.sin));
}
/* cos(x) in format Out (x in radians). */
template <int Out, int F>
constexpr Fixed<Out> cos_to(Fixed<F> x) noexcept {
    const detail::SinCosQ30 r = detail::sincos_q30(detail::angle_units<F>(x.raw()), 1);
    return fixed_cast<Out>(Fixed<30>::from_raw_unchecked(r.cos));
}
/* sin and cos of one angle with one range reduction. */
template <int Out, int F>
constexpr void sincos_to(Fixed<F> x, Fixed<Out>& s, Fixed<Out>& c) noexcept {
    const detail::SinCosQ30 r = detail::sincos_q30(detail::angle_units<F>(x.raw()), 2);
    s = fixed_cast<Out>(Fixed<30>::from_raw_unchecked(r.sin));
    c = fixed_cast<Out>(Fixed<30>::from_raw_unchecked(r.cos));
}
/* Same-format sin/cos (found by ADL, used by ScalarTraits and Eigen). For F = 31 the value
 * +-1 saturates to +-(1 - 2^-31). */
template <int F>
constexpr Fixed<F> sin(Fixed<F> x) noexcept {
    return sin_to<F>(x);
}
template <int F>
constexpr Fixed<F> cos(Fixed<F> x) noexcept {
    return cos_to<F>(x);
}

/* sqrt(x) in format Out, <= 0.5 LSB of Out; x < 0 -> 0 (counted as an event).
 * Requires 0 <= 2 Out - F <= 32. */
template <int Out, int F>
constexpr Fixed<Out> sqrt_to(Fixed<F> x) noexcept {
    constexpr int k = 2 * Out - F; /* raw result = sqrt(x.raw() * 2^k) */
    static_assert(k >= 0 && k <= 32, "sqrt_to<Out>(Fixed<F>): need 0 <= 2*Out - F <= 32");
    if (CRANE_SERVO_FIXED_UNLIKELY(x.raw() < 0)) {
        detail::note_saturation();
        return Fixed<Out>::from_raw_unchecked(0);
    }
    const std::uint64_t n = static_cast<std::uint64_t>(x.raw()) << k;
    return Fixed<Out>::from_raw_unchecked(detail::saturate_signed_mag(detail::isqrt_round(n), false));
}
template <int F>
constexpr Fixed<F> sqrt(Fixed<F> x) noexcept {
    return sqrt_to<F>(x);
}

} // namespace fxp
} // namespace crane_servo

#endif // CRANE_SERVO_FIXED_POINT_HPP / CRANE_SERVO_FIXED_POINT_MATH_HPP

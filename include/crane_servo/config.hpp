// Controller configuration (mirrors cs_config_d of crane_servo.h) and its validation: every
// rule of docs/algorithm.md "Configuration". A configuration that passes validate() cannot
// make the step produce a non-finite value from finite measurements.
#ifndef CRANE_SERVO_CONFIG_HPP
#define CRANE_SERVO_CONFIG_HPP

#include <cstdint>
#include <type_traits>

#include <Eigen/Core>

#include "crane_servo/enhanced_config.hpp"
#include "crane_servo/lspb.hpp"
#include "crane_servo/numerics.hpp"
#include "crane_servo/scalar_traits.hpp"
#include "crane_servo/smooth_correction.hpp"

namespace crane_servo {

// How a move removes the offset that swing damping leaves in the travel reference at t_f
// (docs/algorithm.md "A move"). Values equal CS_CORRECTION_* of crane_servo.h.
enum class CorrectionMode : std::uint8_t {
    kPaper = 0,   // Steps 1-3 of Section IV-A: velocity set at t_f and t_f + t_p/2, no damping
    kSmooth = 1,  // smooth exact-landing move, swing damping on in its first half
};

// Default fault limit on |theta| [rad], about 20 deg (Config::swing_limit; the Python design's
// DesignSettings.swing_limit, hence the generated gains headers). Why this number:
// - beyond normal work: the paper's trips swing 0.25 deg with swing control and 0.7 deg
//   without; the initial swings the closed-loop tests start from are 1-5 deg: 0.35 rad is 4x
//   the largest;
// - well inside where the law stays bounded: 1/cos(0.35) = 1.065, so the swing damping term
//   k_theta dtheta / cos(theta) is within 7 % of its small-angle value, and the computed
//   disturbance's g C S term is at most 0.32 g (validate() allows up to pi/2, where 1/cos is
//   unbounded);
// - the fixed-point formats (fixed_formats_paper.hpp) are derived to cover every swing below
//   it at any rope length in [rope_min, rope_max]: a free swing of amplitude 0.35 rad at
//   rope_min = 0.02 m peaks at dtheta = 2 sqrt(g / l) sin(0.35 / 2) = 7.7 rad/s.
// A larger swing means a collision, a slack rope or a broken sensor: 0 V, latched.
inline constexpr double kDefaultSwingLimit = 0.35;

// Plausibility limit on the travel position [m] (IEEE scalars; fixed point: the Position
// format, +-4 m): a measurement, reset position or target beyond it is a broken sensor or a
// unit error, not a crane (the longest crane runways are a few hundred metres). It keeps every
// product the step forms from it (observer, feedback: gains of order 1e3) far from overflow,
// so a huge finite value faults on its own sample instead of turning the state into inf.
// The rope length has its own range, [rope_min, rope_max], and the swing angle swing_limit.
inline constexpr double kTravelLimit = 1.0e4;

// Field types are the quantity types of Numerics<S> (all S for double and float).
template <typename S>
struct AxisConfig {
    using N = Numerics<S>;
    typename N::ModelA a{};            // exp(-B Ts / J)                      (eq 9-12)
    typename N::ModelB b{};            // K (1 - a) / B       [m/s per V]
    typename N::ModelBd bd{};          // (1 - a) / B         [m/s per unit force]
    typename N::GainPos k_pos{};       // state feedback      (eq 13)
    typename N::GainVel k_vel{};
    typename N::ObserverPos l_pos{};   // predictor observer  (eq 16)
    typename N::ObserverVel l_vel{};
    typename N::ForceScale c{};        // r_g * R_p, scales crane forces into eqs 7-8
    typename N::Force alpha1{};        // Coulomb friction    (eq 17)
    typename N::Force alpha2{};
    typename N::Voltage u_max{};       // voltage limit [V]
    typename N::Acceleration accel_max{};  // trajectory limits
    typename N::Velocity speed_max{};
};

template <typename S>
struct Config {
    using N = Numerics<S>;
    typename N::Time ts{};
    typename N::Mass mass{};
    typename N::SpecificForce gravity{};
    typename N::KTheta k_theta{};
    typename N::Position rope_min{};
    typename N::Position rope_max{};
    typename N::Angle swing_limit{num::constant<typename N::Angle>(kDefaultSwingLimit)};
    std::uint32_t n_final{};       // t_f in samples
    std::uint32_t n_correction{};  // t_p in samples, even
    bool enforce_passivity{true};  // theorem condition iv
    AxisConfig<S> travel{};
    AxisConfig<S> hoist{};
    CorrectionMode correction{CorrectionMode::kPaper};  // C zero-initialised: the paper's
    ControllerMode mode{ControllerMode::kPaper};        // likewise (docs/enhanced_mode.md)
    EnhancedConfig<S> enhanced{};                       // used in the enhanced mode only
};

// Per-axis rules, in the order they are checked. The travel and hoist blocks of ConfigStatus
// list them in this same order (see axis_status()).
enum class AxisRule : std::uint8_t {
    kModelA,
    kModelB,
    kModelBd,
    kFriction,
    kVoltageLimit,
    kAccelLimit,
    kSpeedLimit,
    kClosedLoop,
    kObserver,
};

enum class ConfigStatus : std::uint8_t {
    kOk,
    kNonFinite,
    kSampleTime,
    kMass,
    kGravity,
    kSwingGain,
    kRopeMin,
    kRopeRange,
    kSwingLimit,
    kFinalSamples,
    kCorrectionSamples,
    kPassivity,
    kTravelModelA,
    kTravelModelB,
    kTravelModelBd,
    kTravelFriction,
    kTravelVoltageLimit,
    kTravelAccelLimit,
    kTravelSpeedLimit,
    kTravelClosedLoop,
    kTravelObserver,
    kHoistModelA,
    kHoistModelB,
    kHoistModelBd,
    kHoistFriction,
    kHoistVoltageLimit,
    kHoistAccelLimit,
    kHoistSpeedLimit,
    kHoistClosedLoop,
    kHoistObserver,
    kFixedFormat,  // fixed point: a derived coefficient does not fit its format
    kCorrectionMode,  // correction not paper/smooth, or smooth with n_correction < 8
    kEnhancedMode,    // mode not paper/enhanced; enhanced without smooth correction or in fixed point
    kEnhancedGains,   // enhanced: dist_max <= 0 or an augmented observer not stable
};

constexpr ConfigStatus axis_status(ConfigStatus first, AxisRule rule)
{
    return static_cast<ConfigStatus>(static_cast<int>(first) + static_cast<int>(rule));
}
static_assert(axis_status(ConfigStatus::kTravelModelA, AxisRule::kObserver) ==
                  ConfigStatus::kTravelObserver &&
                  axis_status(ConfigStatus::kHoistModelA, AxisRule::kObserver) ==
                      ConfigStatus::kHoistObserver,
              "ConfigStatus axis blocks must follow AxisRule order");

constexpr const char* message(ConfigStatus status)
{
    switch (status) {
    case ConfigStatus::kOk: return "";
    case ConfigStatus::kNonFinite: return "every configuration value must be finite";
    case ConfigStatus::kSampleTime: return "ts must be > 0";
    case ConfigStatus::kMass: return "mass must be > 0";
    case ConfigStatus::kGravity: return "gravity must be > 0";
    case ConfigStatus::kSwingGain: return "k_theta must be >= 0";
    case ConfigStatus::kRopeMin: return "rope_min must be > 0";
    case ConfigStatus::kRopeRange: return "rope_max must be > rope_min";
    case ConfigStatus::kSwingLimit: return "swing_limit must satisfy 0 < swing_limit <= pi/2";
    case ConfigStatus::kFinalSamples: return "n_final must satisfy 1 <= n_final < 2^31";
    case ConfigStatus::kCorrectionSamples:
        return "n_correction must be even, >= 2, and n_final + n_correction < 2^31";
    case ConfigStatus::kPassivity:
        return "k_theta must be >= 1.5 * hoist.speed_max (theorem iv; enforce_passivity is set)";
    case ConfigStatus::kTravelModelA: return "travel.a must satisfy 0 < a < 1";
    case ConfigStatus::kTravelModelB: return "travel.b must be > 0";
    case ConfigStatus::kTravelModelBd: return "travel.bd must be > 0";
    case ConfigStatus::kTravelFriction: return "travel.alpha1 and travel.alpha2 must be >= 0";
    case ConfigStatus::kTravelVoltageLimit: return "travel.u_max must be > 0";
    case ConfigStatus::kTravelAccelLimit: return "travel.accel_max must be > 0";
    case ConfigStatus::kTravelSpeedLimit: return "travel.speed_max must be > 0";
    case ConfigStatus::kTravelClosedLoop:
        return "travel: eigenvalues of A - B K must be strictly inside the unit circle";
    case ConfigStatus::kTravelObserver:
        return "travel: eigenvalues of A - L C must be strictly inside the unit circle";
    case ConfigStatus::kHoistModelA: return "hoist.a must satisfy 0 < a < 1";
    case ConfigStatus::kHoistModelB: return "hoist.b must be > 0";
    case ConfigStatus::kHoistModelBd: return "hoist.bd must be > 0";
    case ConfigStatus::kHoistFriction: return "hoist.alpha1 and hoist.alpha2 must be >= 0";
    case ConfigStatus::kHoistVoltageLimit: return "hoist.u_max must be > 0";
    case ConfigStatus::kHoistAccelLimit: return "hoist.accel_max must be > 0";
    case ConfigStatus::kHoistSpeedLimit: return "hoist.speed_max must be > 0";
    case ConfigStatus::kHoistClosedLoop:
        return "hoist: eigenvalues of A - B K must be strictly inside the unit circle";
    case ConfigStatus::kHoistObserver:
        return "hoist: eigenvalues of A - L C must be strictly inside the unit circle";
    case ConfigStatus::kFixedFormat:
        return "a coefficient derived from the configuration does not fit its fixed-point format";
    case ConfigStatus::kCorrectionMode:
        return "correction must be paper or smooth; smooth needs n_correction >= 8";
    case ConfigStatus::kEnhancedMode:
        return "mode must be paper or enhanced; enhanced needs correction = smooth, a "
               "floating-point scalar and a build with CRANE_SERVO_ENHANCED_MODE";
    case ConfigStatus::kEnhancedGains:
        return "enhanced: dist_max must be > 0 and the augmented observers' eigenvalues "
               "strictly inside the unit circle";
    }
    return "unknown configuration status";
}

namespace detail {

// Jury test for z^2 + a1 z + a0 of a 2x2 matrix [[m00, m01], [m10, m11]] (a1 = -trace,
// a0 = det): both roots strictly inside the unit circle iff |a0| < 1 and |a1| < 1 + a0.
// Written out so it is usable in a constant expression.
template <typename S>
constexpr bool schur_stable_2x2(S m00, S m01, S m10, S m11)
{
    const S a1 = -(m00 + m11);
    const S a0 = m00 * m11 - m01 * m10;
    const S zero = lit<S>(0.0);
    const S one = lit<S>(1.0);
    const S abs_a0 = a0 < zero ? -a0 : a0;
    const S abs_a1 = a1 < zero ? -a1 : a1;
    return abs_a0 < one && abs_a1 < one + a0;
}

// Jury test for z^3 + c2 z^2 + c1 z + c0: all roots strictly inside the unit circle.
template <typename R>
constexpr bool schur_stable_cubic(R c2, R c1, R c0)
{
    const R one = R(1);
    const R abs_c0 = c0 < R(0) ? -c0 : c0;
    const R m = c1 - c0 * c2;
    const R abs_m = m < R(0) ? -m : m;
    return one + c2 + c1 + c0 > R(0) && one - c2 + c1 - c0 > R(0) && abs_c0 < one &&
           one - c0 * c0 > abs_m;
}

// The augmented observer of one axis, A - L C with A = [[1, Ts, 0], [0, a, -bd], [0, 0, 1]],
// L = [l1, l2, l3]^T, C = [1, 0, 0]: its characteristic polynomial written out.
template <typename R>
constexpr bool augmented_observer_stable(R a, R bd, R ts, R l1, R l2, R l3)
{
    const R c2 = l1 - R(2) - a;
    const R c1 = a - (l1 - R(1)) * (a + R(1)) + ts * l2;
    const R c0 = a * (l1 - R(1)) - ts * l2 - ts * bd * l3;
    return schur_stable_cubic(c2, c1, c0);
}

template <typename S>
constexpr bool enhanced_is_finite(const EnhancedConfig<S>& e)
{
    using R = typename EnhancedConfig<S>::R;
    const R values[] = {e.obs_theta,    e.obs_omega,    e.k_angle,       e.k_rate,
                        e.k_excursion,  e.k_excursion_rate, e.travel_l_pos, e.travel_l_vel,
                        e.travel_l_dist, e.hoist_l_pos, e.hoist_l_vel,   e.hoist_l_dist,
                        e.dist_max};
    for (const R& v : values) {
        if (!ScalarTraits<R>::isfinite(v)) return false;
    }
    return true;
}

// The enhanced mode can be compiled out (-DCRANE_SERVO_ENHANCED_MODE=0): a paper-only build
// (the paper's firmware images) then carries none of its code or state and refuses the mode.
#ifndef CRANE_SERVO_ENHANCED_MODE
#define CRANE_SERVO_ENHANCED_MODE 1
#endif
inline constexpr bool kEnhancedModeBuilt = CRANE_SERVO_ENHANCED_MODE != 0;

// The enhanced mode's rules (docs/enhanced_mode.md "Configuration").
template <typename S>
constexpr ConfigStatus validate_enhanced(const Config<S>& c)
{
    if (c.mode == ControllerMode::kPaper) return ConfigStatus::kOk;
    if (!kEnhancedModeBuilt || c.mode != ControllerMode::kEnhanced ||
        c.correction != CorrectionMode::kSmooth) {
        return ConfigStatus::kEnhancedMode;
    }
    const EnhancedConfig<S>& e = c.enhanced;
    if (!enhanced_is_finite(e)) return ConfigStatus::kNonFinite;
    using R = typename EnhancedConfig<S>::R;
    const R ts = static_cast<R>(num::to_real(c.ts));
    if (!(e.dist_max > R(0)) ||
        !augmented_observer_stable<R>(static_cast<R>(num::to_real(c.travel.a)),
                                      static_cast<R>(num::to_real(c.travel.bd)), ts,
                                      e.travel_l_pos, e.travel_l_vel, e.travel_l_dist) ||
        !augmented_observer_stable<R>(static_cast<R>(num::to_real(c.hoist.a)),
                                      static_cast<R>(num::to_real(c.hoist.bd)), ts,
                                      e.hoist_l_pos, e.hoist_l_vel, e.hoist_l_dist)) {
        return ConfigStatus::kEnhancedGains;
    }
    return ConfigStatus::kOk;
}

template <typename S>
constexpr bool axis_is_finite(const AxisConfig<S>& axis)
{
    const S values[] = {axis.a,      axis.b,      axis.bd,     axis.k_pos, axis.k_vel,
                        axis.l_pos,  axis.l_vel,  axis.c,      axis.alpha1, axis.alpha2,
                        axis.u_max,  axis.accel_max, axis.speed_max};
    for (const S& v : values) {
        if (!ScalarTraits<S>::isfinite(v)) {
            return false;
        }
    }
    return true;
}

template <typename S>
constexpr ConfigStatus validate_axis(const AxisConfig<S>& axis, S ts, ConfigStatus first)
{
    const S zero = lit<S>(0.0);
    const auto fail = [first](AxisRule rule) { return axis_status(first, rule); };
    if (!(axis.a > zero && axis.a < lit<S>(1.0))) return fail(AxisRule::kModelA);
    if (!(axis.b > zero)) return fail(AxisRule::kModelB);
    if (!(axis.bd > zero)) return fail(AxisRule::kModelBd);
    if (!(axis.alpha1 >= zero && axis.alpha2 >= zero)) return fail(AxisRule::kFriction);
    if (!(axis.u_max > zero)) return fail(AxisRule::kVoltageLimit);
    if (!(axis.accel_max > zero)) return fail(AxisRule::kAccelLimit);
    if (!(axis.speed_max > zero)) return fail(AxisRule::kSpeedLimit);
    // A - B K (A = [[1, Ts], [0, a]], B = [0, b]^T) and A - L C (C = [1, 0]), entry by entry.
    if (!schur_stable_2x2(lit<S>(1.0), ts, -axis.b * axis.k_pos, axis.a - axis.b * axis.k_vel)) {
        return fail(AxisRule::kClosedLoop);
    }
    if (!schur_stable_2x2(lit<S>(1.0) - axis.l_pos, ts, -axis.l_vel, axis.a)) {
        return fail(AxisRule::kObserver);
    }
    return ConfigStatus::kOk;
}

// Every rule of docs/algorithm.md "Configuration" in the scalar S itself.
template <typename S>
constexpr ConfigStatus validate_uniform(const Config<S>& c)
{
    using T = ScalarTraits<S>;
    const S scalars[] = {c.ts, c.mass, c.gravity, c.k_theta, c.rope_min, c.rope_max,
                         c.swing_limit};
    for (const S& v : scalars) {
        if (!T::isfinite(v)) return ConfigStatus::kNonFinite;
    }
    if (!detail::axis_is_finite(c.travel) || !detail::axis_is_finite(c.hoist)) {
        return ConfigStatus::kNonFinite;
    }

    const S zero = lit<S>(0.0);
    if (!(c.ts > zero)) return ConfigStatus::kSampleTime;
    if (!(c.mass > zero)) return ConfigStatus::kMass;
    if (!(c.gravity > zero)) return ConfigStatus::kGravity;
    if (!(c.k_theta >= zero)) return ConfigStatus::kSwingGain;
    if (!(c.rope_min > zero)) return ConfigStatus::kRopeMin;
    if (!(c.rope_max > c.rope_min)) return ConfigStatus::kRopeRange;
    if (!(c.swing_limit > zero && c.swing_limit <= lit<S>(1.5707963267948966))) {
        return ConfigStatus::kSwingLimit;
    }
    // The bound keeps every sample index of a move representable (and signed-safe).
    constexpr std::uint32_t kMaxMoveSamples = 0x7FFFFFFFU;
    if (c.n_final < 1U || c.n_final >= kMaxMoveSamples) return ConfigStatus::kFinalSamples;
    if (c.n_correction < 2U || c.n_correction % 2U != 0U ||
        c.n_correction > kMaxMoveSamples - c.n_final) {
        return ConfigStatus::kCorrectionSamples;
    }
    if (c.enforce_passivity && !(c.k_theta >= lit<S>(1.5) * c.hoist.speed_max)) {
        return ConfigStatus::kPassivity;
    }
    if (c.correction != CorrectionMode::kPaper &&
        !(c.correction == CorrectionMode::kSmooth && c.n_correction >= 8U)) {
        return ConfigStatus::kCorrectionMode;
    }
    const ConfigStatus enhanced = detail::validate_enhanced(c);
    if (enhanced != ConfigStatus::kOk) return enhanced;

    const ConfigStatus travel = detail::validate_axis(c.travel, c.ts, ConfigStatus::kTravelModelA);
    if (travel != ConfigStatus::kOk) return travel;
    return detail::validate_axis(c.hoist, c.ts, ConfigStatus::kHoistModelA);
}

}  // namespace detail

// The message for ConfigStatus::kNonFinite naming the first value that is not finite (e.g.
// "travel.k_pos must be finite"); message(kNonFinite) if every value is.
template <typename S>
constexpr const char* nonfinite_message(const Config<S>& c)
{
    using T = ScalarTraits<S>;
#define CRANE_SERVO_FINITE(field) \
    if (!T::isfinite(c.field)) return #field " must be finite";
#define CRANE_SERVO_FINITE_AXIS(axis)                                                  \
    CRANE_SERVO_FINITE(axis.a) CRANE_SERVO_FINITE(axis.b) CRANE_SERVO_FINITE(axis.bd)     \
    CRANE_SERVO_FINITE(axis.k_pos) CRANE_SERVO_FINITE(axis.k_vel)                         \
    CRANE_SERVO_FINITE(axis.l_pos) CRANE_SERVO_FINITE(axis.l_vel) CRANE_SERVO_FINITE(axis.c) \
    CRANE_SERVO_FINITE(axis.alpha1) CRANE_SERVO_FINITE(axis.alpha2)                       \
    CRANE_SERVO_FINITE(axis.u_max) CRANE_SERVO_FINITE(axis.accel_max)                     \
    CRANE_SERVO_FINITE(axis.speed_max)
    CRANE_SERVO_FINITE(ts)
    CRANE_SERVO_FINITE(mass)
    CRANE_SERVO_FINITE(gravity)
    CRANE_SERVO_FINITE(k_theta)
    CRANE_SERVO_FINITE(rope_min)
    CRANE_SERVO_FINITE(rope_max)
    CRANE_SERVO_FINITE(swing_limit)
    CRANE_SERVO_FINITE_AXIS(travel)
    CRANE_SERVO_FINITE_AXIS(hoist)
    if (c.mode != ControllerMode::kPaper) {
        using R = typename EnhancedConfig<S>::R;
#define CRANE_SERVO_FINITE_E(field) \
    if (!ScalarTraits<R>::isfinite(c.enhanced.field)) return "enhanced." #field " must be finite";
        CRANE_SERVO_FINITE_E(obs_theta) CRANE_SERVO_FINITE_E(obs_omega)
        CRANE_SERVO_FINITE_E(k_angle) CRANE_SERVO_FINITE_E(k_rate)
        CRANE_SERVO_FINITE_E(k_excursion) CRANE_SERVO_FINITE_E(k_excursion_rate)
        CRANE_SERVO_FINITE_E(travel_l_pos) CRANE_SERVO_FINITE_E(travel_l_vel)
        CRANE_SERVO_FINITE_E(travel_l_dist) CRANE_SERVO_FINITE_E(hoist_l_pos)
        CRANE_SERVO_FINITE_E(hoist_l_vel) CRANE_SERVO_FINITE_E(hoist_l_dist)
        CRANE_SERVO_FINITE_E(dist_max)
#undef CRANE_SERVO_FINITE_E
    }
#undef CRANE_SERVO_FINITE_AXIS
#undef CRANE_SERVO_FINITE
    return message(ConfigStatus::kNonFinite);
}

// ---- Conversions between configurations of different scalars ----------------------------------

// Converts every value to the field types of Config<To> (one rounding each). Returns nullptr on
// success, else a message naming the first field whose value does not fit its format (fixed
// point only; `out` is then partly written). Finiteness and the rules are validate()'s job.
template <typename To, typename From>
constexpr const char* convert_config(const Config<From>& in, Config<To>& out)
{
    const char* bad = nullptr;
    const auto put = [&bad](auto& to, auto from, const char* message) {
        using Q = std::decay_t<decltype(to)>;
        if (bad != nullptr) return;
        const double v = static_cast<double>(num::to_real(from));
        if (!num::fits<Q>(v)) {
            bad = message;
            return;
        }
        to = num::from_real<Q>(num::to_real(from));
    };
#define CRANE_SERVO_PUT(field) \
    put(out.field, in.field, "configuration value " #field " does not fit its fixed-point format")
    CRANE_SERVO_PUT(ts);
    CRANE_SERVO_PUT(mass);
    CRANE_SERVO_PUT(gravity);
    CRANE_SERVO_PUT(k_theta);
    CRANE_SERVO_PUT(rope_min);
    CRANE_SERVO_PUT(rope_max);
    CRANE_SERVO_PUT(swing_limit);
    CRANE_SERVO_PUT(travel.a);
    CRANE_SERVO_PUT(travel.b);
    CRANE_SERVO_PUT(travel.bd);
    CRANE_SERVO_PUT(travel.k_pos);
    CRANE_SERVO_PUT(travel.k_vel);
    CRANE_SERVO_PUT(travel.l_pos);
    CRANE_SERVO_PUT(travel.l_vel);
    CRANE_SERVO_PUT(travel.c);
    CRANE_SERVO_PUT(travel.alpha1);
    CRANE_SERVO_PUT(travel.alpha2);
    CRANE_SERVO_PUT(travel.u_max);
    CRANE_SERVO_PUT(travel.accel_max);
    CRANE_SERVO_PUT(travel.speed_max);
    CRANE_SERVO_PUT(hoist.a);
    CRANE_SERVO_PUT(hoist.b);
    CRANE_SERVO_PUT(hoist.bd);
    CRANE_SERVO_PUT(hoist.k_pos);
    CRANE_SERVO_PUT(hoist.k_vel);
    CRANE_SERVO_PUT(hoist.l_pos);
    CRANE_SERVO_PUT(hoist.l_vel);
    CRANE_SERVO_PUT(hoist.c);
    CRANE_SERVO_PUT(hoist.alpha1);
    CRANE_SERVO_PUT(hoist.alpha2);
    CRANE_SERVO_PUT(hoist.u_max);
    CRANE_SERVO_PUT(hoist.accel_max);
    CRANE_SERVO_PUT(hoist.speed_max);
#undef CRANE_SERVO_PUT
    out.n_final = in.n_final;
    out.n_correction = in.n_correction;
    out.enforce_passivity = in.enforce_passivity;
    out.correction = in.correction;
    out.mode = in.mode;
    {
        using R = typename EnhancedConfig<To>::R;
        const EnhancedConfig<From>& e = in.enhanced;
        EnhancedConfig<To>& o = out.enhanced;
        o = {static_cast<R>(e.obs_theta),     static_cast<R>(e.obs_omega),
             static_cast<R>(e.k_angle),       static_cast<R>(e.k_rate),
             static_cast<R>(e.k_excursion),   static_cast<R>(e.k_excursion_rate),
             static_cast<R>(e.travel_l_pos),  static_cast<R>(e.travel_l_vel),
             static_cast<R>(e.travel_l_dist), static_cast<R>(e.hoist_l_pos),
             static_cast<R>(e.hoist_l_vel),   static_cast<R>(e.hoist_l_dist),
             static_cast<R>(e.dist_max)};
    }
    return bad;
}

// The exact values of a configuration in the arithmetic of configuration time.
template <typename S>
constexpr Config<typename Numerics<S>::Real> to_real_config(const Config<S>& c)
{
    Config<typename Numerics<S>::Real> r{};
    convert_config(c, r);  // cannot fail: the target is an IEEE type
    return r;
}

// Coefficients the controller derives from a configuration (divisions and products of
// configuration values, done once, never in the step), in N::Real and rounded once each to
// their quantity types.
// Its base holds the LSPB plan constants of both axes (fixed point: per_axis[i], travel and
// hoist; an empty base, no storage, for IEEE types; see LspbAxesConstants in lspb.hpp).
// A second base holds the smooth correction's constants (fixed point; empty for IEEE types).
template <typename S>
struct DerivedCoefficients : LspbAxesConstants<S>, SmoothConstants<S> {
    using N = Numerics<S>;
    typename N::FfPhi phi[2]{};        // (1 - a)/b          feedforward (eq 19), per axis
    typename N::FfGamma gamma[2]{};    // Ts/b
    typename N::FfLambda lambda[2]{};  // bd/b
    typename N::MassC cm[2]{};         // c m                computed disturbance (eqs 4-5)
    typename N::InvTime inv_ts{};      // 1/Ts               swing rate (fixed point)
    typename N::Real half_correction_time{};     // (n_correction/2) Ts (IEEE types)
    typename N::InvTime inv_half_correction_time{};  // its reciprocal (fixed point)
};

namespace detail {
// The formulas of DerivedCoefficients, shared with the components' own configure().
template <typename R>
constexpr R feedforward_phi(R a, R b) { return (lit<R>(1.0) - a) / b; }
template <typename R>
constexpr R feedforward_gamma(R ts, R b) { return ts / b; }
template <typename R>
constexpr R feedforward_lambda(R bd, R b) { return bd / b; }
template <typename R>
constexpr R half_correction_time(std::uint32_t n_correction, R ts)
{
    return ScalarTraits<R>::from_count(n_correction / 2U) * ts;
}
}  // namespace detail

// Computes the derived coefficients of a configuration into `out`: nullptr if all fit their
// formats (always for IEEE types), else a message naming the first that does not.
template <typename S>
constexpr const char* derive(const Config<S>& config, DerivedCoefficients<S>& out)
{
    using N = Numerics<S>;
    using R = typename N::Real;
    const R ts = num::to_real(config.ts);
    const R mass = num::to_real(config.mass);
    const AxisConfig<S>* axes[2] = {&config.travel, &config.hoist};
    for (int i = 0; i < 2; ++i) {
        const AxisConfig<S>& a = *axes[i];
        const R phi = detail::feedforward_phi(num::to_real(a.a), num::to_real(a.b));
        const R gamma = detail::feedforward_gamma(ts, num::to_real(a.b));
        const R lambda = detail::feedforward_lambda(num::to_real(a.bd), num::to_real(a.b));
        const R cm = num::to_real(a.c) * mass;
        if (!num::fits<typename N::FfPhi>(static_cast<double>(phi))) {
            return "derived coefficient phi = (1 - a)/b does not fit its fixed-point format";
        }
        if (!num::fits<typename N::FfGamma>(static_cast<double>(gamma))) {
            return "derived coefficient gamma = Ts/b does not fit its fixed-point format";
        }
        if (!num::fits<typename N::FfLambda>(static_cast<double>(lambda))) {
            return "derived coefficient lambda = bd/b does not fit its fixed-point format";
        }
        if (!num::fits<typename N::MassC>(static_cast<double>(cm))) {
            return "derived coefficient c * mass does not fit its fixed-point format";
        }
        out.phi[i] = num::from_real<typename N::FfPhi>(phi);
        out.gamma[i] = num::from_real<typename N::FfGamma>(gamma);
        out.lambda[i] = num::from_real<typename N::FfLambda>(lambda);
        out.cm[i] = num::from_real<typename N::MassC>(cm);
        if constexpr (num::fixed_v<typename N::Position>) {
            out.per_axis[i] = lspb_constants<S>(a.accel_max, a.speed_max, config.ts);  // LSPB plan
        }
    }
    const R inv_ts = R(1) / ts;
    if (!num::fits<typename N::InvTime>(static_cast<double>(inv_ts))) {
        return "derived coefficient 1/ts does not fit its fixed-point format";
    }
    const R half = detail::half_correction_time(config.n_correction, ts);
    const R inv_half = R(1) / half;
    if (!num::fits<typename N::InvTime>(static_cast<double>(inv_half))) {
        return "derived coefficient 1/(n_correction/2 * ts) does not fit its fixed-point format";
    }
    if (config.correction == CorrectionMode::kSmooth) {  // an O(n_correction) sum: only if used
        if (const char* bad = smooth_constants<S>(config.n_correction, static_cast<double>(ts),
                                                  static_cast<SmoothConstants<S>&>(out))) {
            return bad;
        }
    }
    out.inv_ts = num::from_real<typename N::InvTime>(inv_ts);
    out.half_correction_time = half;
    out.inv_half_correction_time = num::from_real<typename N::InvTime>(inv_half);
    return nullptr;
}

// Coefficients the controller derives at configuration time that must fit their formats (fixed
// point): nullptr if all do, else a message naming the first that does not.
template <typename S>
constexpr const char* derived_format_violation(const Config<S>& config)
{
    if constexpr (!Numerics<S>::kPerQuantity) {
        (void)config;
        return nullptr;
    } else {
        DerivedCoefficients<S> d{};
        return derive(config, d);
    }
}

// Every rule of docs/algorithm.md "Configuration"; the first broken rule is reported. With a
// per-quantity fixed-point S the rules are checked in double on the exact values held, and
// the coefficients derived from them must fit their formats (ConfigStatus::kFixedFormat).
template <typename S>
constexpr ConfigStatus validate(const Config<S>& c)
{
    if constexpr (Numerics<S>::kPerQuantity) {
        // The enhanced mode has no fixed-point formats (docs/enhanced_mode.md).
        if (c.mode != ControllerMode::kPaper) return ConfigStatus::kEnhancedMode;
        const ConfigStatus status = detail::validate_uniform(to_real_config(c));
        if (status != ConfigStatus::kOk) return status;
        return derived_format_violation(c) == nullptr ? ConfigStatus::kOk
                                                      : ConfigStatus::kFixedFormat;
    } else {
        return detail::validate_uniform(c);
    }
}

// A configuration with its validation status and derived coefficients: what configure() works
// from. prepare() is a constant expression for a constant configuration, so a firmware can
// validate and derive at compile time (static_assert on status) and link none of it.
template <typename S>
struct PreparedConfig {
    Config<S> config{};
    DerivedCoefficients<S> derived{};
    ConfigStatus status{ConfigStatus::kNonFinite};
};

template <typename S>
constexpr PreparedConfig<S> prepare(const Config<S>& config)
{
    PreparedConfig<S> p{};
    p.config = config;
    p.status = validate(config);
    if (p.status == ConfigStatus::kOk && derive(config, p.derived) != nullptr) {
        p.status = ConfigStatus::kFixedFormat;  // unreachable: validate() checked the formats
    }
    return p;
}

}  // namespace crane_servo

#endif  // CRANE_SERVO_CONFIG_HPP

// C ABI of crane_servo (include/crane_servo/crane_servo.h): a thin shim over
// crane_servo::ServoController<S>. One template per call serves the _d, _f and _q (fixed
// point, crane_servo::PaperFixed) entry points; for _q the templates convert at the edge.
// Nothing is allocated (placement new into caller storage), nothing throws (built with
// -fno-exceptions), and every failure is a status plus a static message.
#include "crane_servo/crane_servo.h"

#include <cstdint>
#include <new>
#include <type_traits>

#include "crane_servo/c_config.hpp"
#include "crane_servo/servo.hpp"

namespace cs = crane_servo;

// The opaque handles of the C header, completed here. `magic` tells an initialised handle
// of this variant from arbitrary memory and from another variant's handle: it is the first
// member, so that checking it never reads past a smaller handle passed to the wrong function.
struct cs_controller_d {
    std::uint32_t magic;
    cs::ServoController<double> controller;
};
struct cs_controller_f {
    std::uint32_t magic;
    cs::ServoController<float> controller;
};
struct cs_controller_q {
    std::uint32_t magic;
    cs::ServoController<cs::PaperFixed> controller;
};

namespace {

template <typename Handle>
constexpr std::uint32_t kMagic = 0U;
template <>
constexpr std::uint32_t kMagic<cs_controller_d> = 0x44525343U;  // bytes "CSRD"
template <>
constexpr std::uint32_t kMagic<cs_controller_f> = 0x46525343U;  // bytes "CSRF"
template <>
constexpr std::uint32_t kMagic<cs_controller_q> = 0x51525343U;  // bytes "CSRQ"
constexpr std::size_t max_align(std::size_t a, std::size_t b) { return a > b ? a : b; }
constexpr std::size_t kStorageAlign =
    max_align(max_align(alignof(cs_controller_d), alignof(cs_controller_f)),
              alignof(cs_controller_q));

// No destroy call exists in the ABI: the caller may drop or reuse the storage at any time.
static_assert(std::is_trivially_destructible<cs_controller_d>::value &&
                  std::is_trivially_destructible<cs_controller_f>::value &&
                  std::is_trivially_destructible<cs_controller_q>::value,
              "handles must be trivially destructible");

static_assert(cs::fault::kNonFinite == CS_FAULT_NONFINITE &&
                  cs::fault::kRopeLength == CS_FAULT_ROPE_LENGTH &&
                  cs::fault::kSwingAngle == CS_FAULT_SWING_ANGLE &&
                  cs::fault::kLatched == CS_FAULT_LATCHED &&
                  cs::fault::kTravelPosition == CS_FAULT_TRAVEL_POSITION,
              "fault bits must match crane_servo.h");
static_assert(cs::flag::kSaturatedTravel == CS_FLAG_SAT_X &&
                  cs::flag::kSaturatedHoist == CS_FLAG_SAT_L && cs::flag::kMoving == CS_FLAG_MOVING &&
                  cs::flag::kSwingDamping == CS_FLAG_SWING_DAMPING &&
                  cs::flag::kCorrection == CS_FLAG_CORRECTION &&
                  cs::flag::kFixedSaturated == CS_FLAG_FIXED_SATURATED,
              "flag bits must match crane_servo.h");
static_assert(static_cast<int>(cs::CorrectionMode::kPaper) == CS_CORRECTION_PAPER &&
                  static_cast<int>(cs::CorrectionMode::kSmooth) == CS_CORRECTION_SMOOTH,
              "correction modes must match crane_servo.h");
static_assert(static_cast<int>(cs::ControllerMode::kPaper) == CS_MODE_PAPER &&
                  static_cast<int>(cs::ControllerMode::kEnhanced) == CS_MODE_ENHANCED,
              "controller modes must match crane_servo.h");
static_assert(static_cast<int>(cs::Phase::kIdle) == CS_PHASE_IDLE &&
                  static_cast<int>(cs::Phase::kMotion) == CS_PHASE_MOTION &&
                  static_cast<int>(cs::Phase::kCorrection) == CS_PHASE_CORRECTION,
              "phases must match crane_servo.h");

// Bare-metal targets have no thread support in the runtime; one controller task is assumed.
#if defined(CRANE_SERVO_BARE_METAL)
#define CRANE_SERVO_THREAD_LOCAL
#else
#define CRANE_SERVO_THREAD_LOCAL thread_local
#endif

CRANE_SERVO_THREAD_LOCAL const char* g_last_error = "";

cs_status succeed()
{
    g_last_error = "";
    return CS_OK;
}

cs_status fail(cs_status status, const char* message)
{
    g_last_error = message;
    return status;
}

// The C types of one scalar.
template <typename S>
struct Abi;
template <>
struct Abi<double> {
    using Io = double;
    using Handle = cs_controller_d;
    using Config = cs_config_d;
    using Signals = cs_signals_d;
    using Reference = cs_reference_d;
};
template <>
struct Abi<float> {
    using Io = float;
    using Handle = cs_controller_f;
    using Config = cs_config_f;
    using Signals = cs_signals_f;
    using Reference = cs_reference_f;
};

template <>
struct Abi<cs::PaperFixed> {
    using Io = double;
    using Handle = cs_controller_q;
    using Config = cs_config_d;
    using Signals = cs_signals_d;
    using Reference = cs_reference_d;
};

template <typename S>
using HandleOf = typename Abi<S>::Handle;
template <typename S>
using IoOf = typename Abi<S>::Io;
template <typename S>
constexpr bool kFixedAbi = cs::Numerics<S>::kPerQuantity;

// Edge conversion of one input: false if it is not finite or does not fit Q (q is then the
// nearest representable value, without counting a saturation event).
template <typename Q, typename Io>
bool edge(Io v, Q& q)
{
    if constexpr (cs::num::is_fixed<Q>::value) {
        const double d = static_cast<double>(v);
        if (!(d == d) || d - d != 0.0) {  // NaN or infinite
            q = Q::from_raw_unchecked(0);
            return false;
        }
        if (!Q::representable(d)) {
            q = d > 0.0 ? Q::max() : Q::lowest();
            return false;
        }
        q = Q(d);
        return true;
    } else {
        q = v;
        return true;
    }
}

template <typename Io>
bool is_finite(Io v)
{
    return v == v && v - v == Io(0);
}

template <typename Io, typename Q>
Io out_value(Q v)
{
    return static_cast<Io>(cs::num::to_real(v));
}

template <typename S>
cs_status to_cpp_uniform(const typename Abi<S>::Config* c, cs::Config<S>& out);

// Converts and validates; on failure the last error says which rule broke.
template <typename S>
cs_status to_cpp(const typename Abi<S>::Config* c, cs::Config<S>& out)
{
    if constexpr (kFixedAbi<S>) {
        // The rules in double first (finiteness, ...), then the formats, then the rules again
        // on the values as rounded to their formats.
        cs::Config<double> d;
        const cs_status status = to_cpp<double>(c, d);
        if (status != CS_OK) return status;
        const char* bad = cs::convert_config(d, out);
        if (bad == nullptr) bad = cs::derived_format_violation(out);
        if (bad != nullptr) return fail(CS_ERR_CONFIG, bad);
        const cs::ConfigStatus rounded = cs::validate(out);
        if (rounded != cs::ConfigStatus::kOk) return fail(CS_ERR_CONFIG, cs::message(rounded));
        return succeed();
    } else {
        return to_cpp_uniform<S>(c, out);
    }
}

template <typename S>
cs_status to_cpp_uniform(const typename Abi<S>::Config* c, cs::Config<S>& out)
{
    if (c == nullptr) return fail(CS_ERR_NULL, "config must not be NULL");
    if (c->enforce_passivity != 0 && c->enforce_passivity != 1) {
        return fail(CS_ERR_CONFIG, "enforce_passivity must be 0 or 1");
    }
    if (c->correction != CS_CORRECTION_PAPER && c->correction != CS_CORRECTION_SMOOTH) {
        return fail(CS_ERR_CONFIG, "correction must be CS_CORRECTION_PAPER or _SMOOTH");
    }
    if (c->mode != CS_MODE_PAPER && c->mode != CS_MODE_ENHANCED) {
        return fail(CS_ERR_CONFIG, "mode must be CS_MODE_PAPER or CS_MODE_ENHANCED");
    }
    out = cs::from_c(*c);
    const cs::ConfigStatus status = cs::validate(out);
    if (status == cs::ConfigStatus::kNonFinite) {
        return fail(CS_ERR_CONFIG, cs::nonfinite_message(out));
    }
    if (status != cs::ConfigStatus::kOk) return fail(CS_ERR_CONFIG, cs::message(status));
    return succeed();
}

cs_status to_c(cs::Status status)
{
    switch (status) {
    case cs::Status::kOk: return succeed();
    case cs::Status::kNotConfigured:
    case cs::Status::kNotReset: return fail(CS_ERR_NOT_READY, cs::message(status));
    case cs::Status::kBusy: return fail(CS_ERR_BUSY, cs::message(status));
    case cs::Status::kInitialState:
    case cs::Status::kTargetNonFinite:
    case cs::Status::kRopeTarget:
    case cs::Status::kProfileTooLong:
    case cs::Status::kResetRange:
    case cs::Status::kTravelTarget:
    case cs::Status::kMoveFormat: return fail(CS_ERR_MOVE, cs::message(status));
    case cs::Status::kFault: return fail(CS_FAULT, cs::message(status));
    }
    return fail(CS_ERR_NOT_READY, "unknown controller status");
}

template <typename Handle>
cs_status check(const Handle* h)
{
    if (h == nullptr) return fail(CS_ERR_NULL, "controller handle must not be NULL");
    if (h->magic != kMagic<Handle>) {
        return fail(CS_ERR_NOT_READY,
                    "controller handle is not initialised (or is another variant's handle)");
    }
    return CS_OK;
}

template <typename S>
cs_status init(void* storage, std::size_t size, const typename Abi<S>::Config* config,
               HandleOf<S>** out)
{
    if (out != nullptr) *out = nullptr;
    if (storage == nullptr || out == nullptr) {
        return fail(CS_ERR_NULL, "storage and out must not be NULL");
    }
    if (size < sizeof(HandleOf<S>)) {
        return fail(CS_ERR_STORAGE, "storage is smaller than cs_storage_size_*()");
    }
    if (reinterpret_cast<std::uintptr_t>(storage) % kStorageAlign != 0U) {
        return fail(CS_ERR_STORAGE, "storage is not aligned to cs_storage_align()");
    }
    cs::Config<S> cpp;
    const cs_status status = to_cpp<S>(config, cpp);
    if (status != CS_OK) return status;

    HandleOf<S>* h = ::new (storage) HandleOf<S>{};
    h->controller.configure(cpp);  // cannot fail: validated above
    h->magic = kMagic<HandleOf<S>>;
    *out = h;
    return succeed();
}

template <typename S>
cs_status validate(const typename Abi<S>::Config* config)
{
    cs::Config<S> cpp;
    return to_cpp<S>(config, cpp);
}

template <typename S>
cs_status reset(HandleOf<S>* h, IoOf<S> x0, IoOf<S> l0)
{
    using Position = typename cs::Numerics<S>::Position;
    const cs_status status = check(h);
    if (status != CS_OK) return status;
    Position qx0;
    Position ql0;
    const bool fits_x = edge(x0, qx0);
    const bool fits_l = edge(l0, ql0);
    if (!fits_x || !fits_l) {
        if (!h->controller.configured()) return to_c(cs::Status::kNotConfigured);
        return fail(CS_ERR_MOVE, !fits_x ? "x0 must be finite and fit the position format"
                                         : "l0 must be finite and fit the position format");
    }
    return to_c(h->controller.reset(qx0, ql0));
}

template <typename S>
cs_status start_move(HandleOf<S>* h, IoOf<S> x_target_io, IoOf<S> l_target_io, int zone)
{
    using Position = typename cs::Numerics<S>::Position;
    const cs_status status = check(h);
    if (status != CS_OK) return status;
    // A plain int until checked: an out-of-range value loaded as the enum is undefined.
    if (zone != CS_HOIST_ACCELERATING && zone != CS_HOIST_DECELERATING) {
        return fail(CS_ERR_MOVE, "zone must be CS_HOIST_ACCELERATING or CS_HOIST_DECELERATING");
    }
    const cs::HoistZone cpp_zone = zone == CS_HOIST_DECELERATING ? cs::HoistZone::kDecelerating
                                                                 : cs::HoistZone::kAccelerating;
    Position x_target;
    Position l_target;
    const bool fits_x = edge(x_target_io, x_target);
    const bool fits_l = edge(l_target_io, l_target);
    if (!fits_x || !fits_l) {
        if (h->controller.moving()) return to_c(cs::Status::kBusy);
        return fail(CS_ERR_MOVE, !fits_x ? "x_target must be finite and fit the position format"
                                         : "l_target must be finite and fit the position format");
    }
    return to_c(h->controller.start_move(x_target, l_target, cpp_zone));
}

// A measurement converted at the edge; one that does not fit its format (or is not finite)
// is refused as the fault it stands for: 0, or the fault bits.
template <typename S>
std::uint32_t edge_measurement(IoOf<S> y_x, IoOf<S> y_l, IoOf<S> y_theta,
                               typename cs::Numerics<S>::Position& qx,
                               typename cs::Numerics<S>::Position& ql,
                               typename cs::Numerics<S>::Angle& qtheta)
{
    using Io = IoOf<S>;
    std::uint32_t faults = 0U;
    if (!edge(y_x, qx)) faults |= is_finite(y_x) ? cs::fault::kTravelPosition
                                                 : cs::fault::kNonFinite;
    if (!edge(y_l, ql)) faults |= (y_l == y_l && y_l - y_l == Io(0)) ? cs::fault::kRopeLength
                                                                     : cs::fault::kNonFinite;
    if (!edge(y_theta, qtheta)) {
        faults |= (y_theta == y_theta && y_theta - y_theta == Io(0)) ? cs::fault::kSwingAngle
                                                                     : cs::fault::kNonFinite;
    }
    return faults;
}

template <typename S>
cs_status step(HandleOf<S>* h, IoOf<S> y_x, IoOf<S> y_l, IoOf<S> y_theta, IoOf<S>* u)
{
    using N = cs::Numerics<S>;
    using Io = IoOf<S>;
    if (u == nullptr) return fail(CS_ERR_NULL, "u must not be NULL");
    u[0] = Io(0);
    u[1] = Io(0);
    const cs_status status = check(h);
    if (status != CS_OK) return status;
    typename N::Position qx;
    typename N::Position ql;
    typename N::Angle qtheta;
    const std::uint32_t faults = edge_measurement<S>(y_x, y_l, y_theta, qx, ql, qtheta);
    if (faults != 0U) return to_c(h->controller.reject_measurement(faults, qx, ql, qtheta));
    cs::Axes<typename N::Voltage> applied;
    const cs_status result = to_c(h->controller.step(qx, ql, qtheta, applied));
    u[0] = out_value<Io>(applied(cs::kTravel));
    u[1] = out_value<Io>(applied(cs::kHoist));
    return result;
}

// A user's reference sample: every value converted at the edge, refused if one is not finite
// or does not fit its format.
template <typename S>
cs_status step_with_reference(HandleOf<S>* h, const typename Abi<S>::Reference* ref,
                              IoOf<S> y_x, IoOf<S> y_l, IoOf<S> y_theta, IoOf<S>* u)
{
    using N = cs::Numerics<S>;
    using Io = IoOf<S>;
    if (u == nullptr || ref == nullptr) return fail(CS_ERR_NULL, "ref and u must not be NULL");
    u[0] = Io(0);
    u[1] = Io(0);
    const cs_status status = check(h);
    if (status != CS_OK) return status;
    if (h->controller.moving()) return to_c(cs::Status::kBusy);
    if (ref->phase < CS_PHASE_IDLE || ref->phase > CS_PHASE_CORRECTION ||
        (ref->swing_damping != 0 && ref->swing_damping != 1)) {
        return fail(CS_ERR_MOVE, "reference phase must be a cs_phase, swing_damping 0 or 1");
    }
    cs::ReferenceSample<S> r;
    bool fits = true;
    for (int i = 0; i < 2; ++i) {
        fits = edge(ref->x_r[2 * i], r.state.position(i)) && fits;
        fits = edge(ref->x_r[2 * i + 1], r.state.velocity(i)) && fits;
        fits = edge(ref->a_r[i], r.acceleration(i)) && fits;
        fits = cs::num::isfinite(r.state.position(i)) && cs::num::isfinite(r.state.velocity(i)) &&
               cs::num::isfinite(r.acceleration(i)) && fits;
    }
    if (!fits) return fail(CS_ERR_MOVE, "reference values must be finite and fit their formats");
    r.phase = static_cast<cs::Phase>(ref->phase);
    r.swing_damping = ref->swing_damping == 1;
    typename N::Position qx;
    typename N::Position ql;
    typename N::Angle qtheta;
    const std::uint32_t faults = edge_measurement<S>(y_x, y_l, y_theta, qx, ql, qtheta);
    if (faults != 0U) return to_c(h->controller.reject_measurement(faults, qx, ql, qtheta));
    cs::Axes<typename N::Voltage> applied;
    const cs_status result =
        to_c(h->controller.step_with_reference(r, qx, ql, qtheta, applied));
    u[0] = out_value<Io>(applied(cs::kTravel));
    u[1] = out_value<Io>(applied(cs::kHoist));
    return result;
}

template <typename S>
cs_status step_many(HandleOf<S>* h, const IoOf<S>* y, std::size_t n, IoOf<S>* u,
                    std::size_t* done)
{
    if (done != nullptr) *done = 0U;
    if (n > 0U && (y == nullptr || u == nullptr)) {
        return fail(CS_ERR_NULL, "y and u must not be NULL");
    }
    const cs_status status = check(h);
    if (status != CS_OK) return status;
    for (std::size_t i = 0U; i < n; ++i) {
        const cs_status result = step<S>(h, y[3U * i], y[3U * i + 1U], y[3U * i + 2U], u + 2U * i);
        if (result != CS_OK && result != CS_FAULT) return result;
        if (done != nullptr) *done = i + 1U;
        if (result == CS_FAULT) return result;
    }
    return succeed();
}

template <typename Io, typename Q, std::size_t N>
void copy(Io (&to)[N], const Eigen::Array<Q, static_cast<int>(N), 1>& from)
{
    for (std::size_t i = 0U; i < N; ++i) {
        to[i] = out_value<Io>(from(static_cast<Eigen::Index>(i)));
    }
}

template <typename Io, typename P, typename A>
void copy(Io (&to)[3], const cs::MeasurementTriple<P, A>& from)
{
    to[0] = out_value<Io>(from.x);
    to[1] = out_value<Io>(from.l);
    to[2] = out_value<Io>(from.theta);
}

template <typename Io, typename S>
void copy_state(Io (&to)[4], const cs::AxesState<S>& from)
{
    to[0] = out_value<Io>(from.position(cs::kTravel));
    to[1] = out_value<Io>(from.velocity(cs::kTravel));
    to[2] = out_value<Io>(from.position(cs::kHoist));
    to[3] = out_value<Io>(from.velocity(cs::kHoist));
}

template <typename S>
cs_status signals_get(const HandleOf<S>* h, typename Abi<S>::Signals* out)
{
    if (out == nullptr) return fail(CS_ERR_NULL, "out must not be NULL");
    const cs_status status = check(h);
    if (status != CS_OK) return status;
    const cs::Signals<S>& s = h->controller.signals();
    out->sample = s.sample;
    out->phase = static_cast<std::int32_t>(s.phase);
    out->faults = s.faults;
    out->flags = s.flags;
    copy(out->y, s.y);
    out->dtheta = out_value<IoOf<S>>(s.dtheta);
    copy(out->a_r, s.a_r);
    copy(out->u_c, s.u_c);
    copy_state(out->x_rm, s.reference);
    copy_state(out->x_hat, s.estimate);
    copy(out->fd_hat, s.fd_hat);
    copy(out->u_ff, s.u_ff);
    copy(out->u_fb, s.u_fb);
    copy(out->u_raw, s.u_raw);
    copy(out->u, s.u);
    return succeed();
}

}  // namespace

extern "C" {

const char* cs_version(void) { return CRANE_SERVO_VERSION_STRING; }

const char* cs_last_error(void) { return g_last_error; }

const char* cs_status_name(int status)
{
    switch (status) {
    case CS_OK: return "CS_OK";
    case CS_ERR_NULL: return "CS_ERR_NULL";
    case CS_ERR_STORAGE: return "CS_ERR_STORAGE";
    case CS_ERR_CONFIG: return "CS_ERR_CONFIG";
    case CS_ERR_NOT_READY: return "CS_ERR_NOT_READY";
    case CS_ERR_BUSY: return "CS_ERR_BUSY";
    case CS_ERR_MOVE: return "CS_ERR_MOVE";
    case CS_FAULT: return "CS_FAULT";
    }
    return "CS_UNKNOWN";
}

size_t cs_storage_align(void) { return kStorageAlign; }

size_t cs_storage_size_d(void) { return sizeof(cs_controller_d); }
cs_status cs_init_d(void* storage, size_t size, const cs_config_d* config, cs_controller_d** out)
{
    return init<double>(storage, size, config, out);
}
cs_status cs_validate_d(const cs_config_d* config) { return validate<double>(config); }
cs_status cs_reset_d(cs_controller_d* ctl, double x0, double l0)
{
    return reset<double>(ctl, x0, l0);
}
cs_status cs_start_move_d(cs_controller_d* ctl, double x_target, double l_target, int zone)
{
    return start_move<double>(ctl, x_target, l_target, zone);
}
cs_status cs_step_d(cs_controller_d* ctl, double y_x, double y_l, double y_theta, double* u)
{
    return step<double>(ctl, y_x, y_l, y_theta, u);
}
cs_status cs_signals_get_d(const cs_controller_d* ctl, cs_signals_d* out)
{
    return signals_get<double>(ctl, out);
}
cs_status cs_step_with_reference_d(cs_controller_d* ctl, const cs_reference_d* ref, double y_x,
                                   double y_l, double y_theta, double* u)
{
    return step_with_reference<double>(ctl, ref, y_x, y_l, y_theta, u);
}
cs_status cs_step_many_d(cs_controller_d* ctl, const double* y, size_t n, double* u,
                         size_t* done)
{
    return step_many<double>(ctl, y, n, u, done);
}

size_t cs_storage_size_f(void) { return sizeof(cs_controller_f); }
cs_status cs_init_f(void* storage, size_t size, const cs_config_f* config, cs_controller_f** out)
{
    return init<float>(storage, size, config, out);
}
cs_status cs_validate_f(const cs_config_f* config) { return validate<float>(config); }
cs_status cs_reset_f(cs_controller_f* ctl, float x0, float l0)
{
    return reset<float>(ctl, x0, l0);
}
cs_status cs_start_move_f(cs_controller_f* ctl, float x_target, float l_target, int zone)
{
    return start_move<float>(ctl, x_target, l_target, zone);
}
cs_status cs_step_f(cs_controller_f* ctl, float y_x, float y_l, float y_theta, float* u)
{
    return step<float>(ctl, y_x, y_l, y_theta, u);
}
cs_status cs_signals_get_f(const cs_controller_f* ctl, cs_signals_f* out)
{
    return signals_get<float>(ctl, out);
}
cs_status cs_step_with_reference_f(cs_controller_f* ctl, const cs_reference_f* ref, float y_x,
                                   float y_l, float y_theta, float* u)
{
    return step_with_reference<float>(ctl, ref, y_x, y_l, y_theta, u);
}
cs_status cs_step_many_f(cs_controller_f* ctl, const float* y, size_t n, float* u, size_t* done)
{
    return step_many<float>(ctl, y, n, u, done);
}

size_t cs_storage_size_q(void) { return sizeof(cs_controller_q); }
cs_status cs_init_q(void* storage, size_t size, const cs_config_d* config, cs_controller_q** out)
{
    return init<cs::PaperFixed>(storage, size, config, out);
}
cs_status cs_validate_q(const cs_config_d* config) { return validate<cs::PaperFixed>(config); }
cs_status cs_reset_q(cs_controller_q* ctl, double x0, double l0)
{
    return reset<cs::PaperFixed>(ctl, x0, l0);
}
cs_status cs_start_move_q(cs_controller_q* ctl, double x_target, double l_target, int zone)
{
    return start_move<cs::PaperFixed>(ctl, x_target, l_target, zone);
}
cs_status cs_step_q(cs_controller_q* ctl, double y_x, double y_l, double y_theta, double* u)
{
    return step<cs::PaperFixed>(ctl, y_x, y_l, y_theta, u);
}
cs_status cs_signals_get_q(const cs_controller_q* ctl, cs_signals_d* out)
{
    return signals_get<cs::PaperFixed>(ctl, out);
}
cs_status cs_step_with_reference_q(cs_controller_q* ctl, const cs_reference_d* ref, double y_x,
                                   double y_l, double y_theta, double* u)
{
    return step_with_reference<cs::PaperFixed>(ctl, ref, y_x, y_l, y_theta, u);
}
cs_status cs_step_many_q(cs_controller_q* ctl, const double* y, size_t n, double* u,
                         size_t* done)
{
    return step_many<cs::PaperFixed>(ctl, y, n, u, done);
}

uint32_t cs_fixed_saturations(void) { return cs::fixed_saturation_count(); }
void cs_fixed_saturations_reset(void) { cs::reset_fixed_saturation_count(); }

}  // extern "C"

// libFuzzer harness of the C ABI (crane_servo.h, src/crane_servo_c_api.cpp), all three
// variants (_d, _f, _q): a configuration perturbed from the paper's, then a random sequence
// of calls (reset, start_move, step, step_many, step_with_reference, signals) with values
// drawn from the edges (NaN, inf, huge, the limits) and from the plausible range. Checked
// on every call (abort = finding):
//  - a step that returns CS_OK writes finite voltages with |u| <= u_max;
//  - any other status writes u = {0, 0};
//  - a fault latches: until a successful reset every step is a fault flagged LATCHED;
//  - a fault leaves the state as it was: consecutive faulted steps report the same estimate;
//  - the estimate in the signals is always finite; init fails with *out = NULL, and
//    cs_validate_* agrees with cs_init_*.
// The number of C ABI calls is printed at exit (`make fuzz`: >= 10^7).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "crane_servo/crane_servo.h"
#include "paper_design.hpp"

namespace {

std::uint64_t g_calls = 0;

void report() { std::printf("c_abi_calls: %llu\n", static_cast<unsigned long long>(g_calls)); }

void check(bool ok, const char* what)
{
    if (!ok) {
        std::fprintf(stderr, "C ABI invariant broken: %s\n", what);
        std::abort();
    }
}

// The paper's controller configuration (tests/cpp/paper_design.hpp).
cs_config_d paper_config() { return crane_servo_test::paper_config_as<cs_config_d>(0.35); }

// The fuzzer's bytes, read as decisions and values (zeros once exhausted).
struct Input {
    const std::uint8_t* p;
    std::size_t n;
    bool empty() const { return n == 0U; }
    std::uint8_t byte()
    {
        if (n == 0U) return 0U;
        --n;
        return *p++;
    }
    template <typename T>
    T raw()
    {
        T v{};
        unsigned char b[sizeof(T)] = {};
        for (auto& c : b) c = byte();
        std::memcpy(&v, b, sizeof v);
        return v;
    }
    // A value from the edges or the plausible range of a crane (metres, radians).
    template <typename Io>
    Io value()
    {
        constexpr Io kEdges[] = {
            Io(0),
            -Io(0),
            std::numeric_limits<Io>::quiet_NaN(),
            std::numeric_limits<Io>::infinity(),
            -std::numeric_limits<Io>::infinity(),
            std::numeric_limits<Io>::max(),
            std::numeric_limits<Io>::lowest(),
            std::numeric_limits<Io>::denorm_min(),
            Io(1e4),
            Io(-1e4),
            Io(3.9),
            Io(-3.9),
            Io(0.02),
            Io(0.6),
            Io(0.35),
            Io(-0.35),
        };
        const std::uint8_t kind = byte();
        if (kind < 48U) return kEdges[kind % 16U];
        if (kind < 64U) return raw<Io>();
        // Plausible: x in +-1.6 m, l around 0.3 m, theta around 0 (one 16-bit step each).
        const auto k = static_cast<std::int16_t>(raw<std::uint16_t>());
        return Io(k) * Io(5e-5) + (kind < 128U ? Io(0.3) : Io(0));
    }
};

// The _d, _f and _q halves behind one name.
template <char V>
struct Api;
template <>
struct Api<'d'> {
    using Io = double;
    using Handle = cs_controller_d;
    using Config = cs_config_d;
    using Signals = cs_signals_d;
    using Reference = cs_reference_d;
    static constexpr auto size = cs_storage_size_d;
    static constexpr auto init = cs_init_d;
    static constexpr auto validate = cs_validate_d;
    static constexpr auto reset = cs_reset_d;
    static constexpr auto start_move = cs_start_move_d;
    static constexpr auto step = cs_step_d;
    static constexpr auto signals = cs_signals_get_d;
    static constexpr auto step_many = cs_step_many_d;
    static constexpr auto step_with_reference = cs_step_with_reference_d;
    static constexpr double kUTolerance = 0.0;
};
template <>
struct Api<'f'> {
    using Io = float;
    using Handle = cs_controller_f;
    using Config = cs_config_f;
    using Signals = cs_signals_f;
    using Reference = cs_reference_f;
    static constexpr auto size = cs_storage_size_f;
    static constexpr auto init = cs_init_f;
    static constexpr auto validate = cs_validate_f;
    static constexpr auto reset = cs_reset_f;
    static constexpr auto start_move = cs_start_move_f;
    static constexpr auto step = cs_step_f;
    static constexpr auto signals = cs_signals_get_f;
    static constexpr auto step_many = cs_step_many_f;
    static constexpr auto step_with_reference = cs_step_with_reference_f;
    static constexpr double kUTolerance = 0.0;
};
template <>
struct Api<'q'> {
    using Io = double;
    using Handle = cs_controller_q;
    using Config = cs_config_d;
    using Signals = cs_signals_d;
    using Reference = cs_reference_d;
    static constexpr auto size = cs_storage_size_q;
    static constexpr auto init = cs_init_q;
    static constexpr auto validate = cs_validate_q;
    static constexpr auto reset = cs_reset_q;
    static constexpr auto start_move = cs_start_move_q;
    static constexpr auto step = cs_step_q;
    static constexpr auto signals = cs_signals_get_q;
    static constexpr auto step_many = cs_step_many_q;
    static constexpr auto step_with_reference = cs_step_with_reference_q;
    // u_max rounded to the Voltage format may exceed the double by half an LSB (< 1e-6 V).
    static constexpr double kUTolerance = 1e-6;
};

template <typename Io>
void to_io(const cs_config_d& d, cs_config_d& out, Io)
{
    out = d;
}
void to_io(const cs_config_d& d, cs_config_f& out, float)
{
    const auto f = [](double v) { return static_cast<float>(v); };
    const auto axis = [&f](const cs_axis_config_d& a) {
        return cs_axis_config_f{f(a.a),     f(a.b),      f(a.bd),     f(a.k_pos), f(a.k_vel),
                                f(a.l_pos), f(a.l_vel),  f(a.c),      f(a.alpha1),
                                f(a.alpha2), f(a.u_max), f(a.accel_max), f(a.speed_max)};
    };
    const auto enhanced = [&f](const cs_enhanced_d& e) {
        return cs_enhanced_f{f(e.obs_theta),    f(e.obs_omega),    f(e.k_angle),
                             f(e.k_rate),       f(e.k_excursion),  f(e.k_excursion_rate),
                             f(e.travel_l_pos), f(e.travel_l_vel), f(e.travel_l_dist),
                             f(e.hoist_l_pos),  f(e.hoist_l_vel),  f(e.hoist_l_dist),
                             f(e.dist_max)};
    };
    out = cs_config_f{f(d.ts),       f(d.mass),     f(d.gravity),   f(d.k_theta),
                      f(d.rope_min), f(d.rope_max), f(d.swing_limit), d.n_final,
                      d.n_correction, d.enforce_passivity, axis(d.travel), axis(d.hoist),
                      d.correction, d.mode, enhanced(d.enhanced)};
}

// Perturbs one field of the configuration (its floating fields as an array of Io).
template <typename Config, typename Io>
void mutate(Config& c, Input& in)
{
    constexpr std::size_t kFloats = 7U;
    constexpr std::size_t kAxis = 13U;
    constexpr std::size_t kEnhanced = 13U;
    constexpr std::size_t kFloating = kFloats + 2U * kAxis + kEnhanced;
    const std::uint8_t field = in.byte() % (kFloating + 5U);
    Io* head = &c.ts;
    Io* travel = &c.travel.a;
    Io* hoist = &c.hoist.a;
    Io* enhanced = &c.enhanced.obs_theta;
    if (field < kFloats) {
        head[field] = in.value<Io>();
    } else if (field < kFloats + kAxis) {
        travel[field - kFloats] = in.value<Io>();
    } else if (field < kFloats + 2U * kAxis) {
        hoist[field - kFloats - kAxis] = in.value<Io>();
    } else if (field < kFloating) {
        enhanced[field - kFloats - 2U * kAxis] = in.value<Io>();
    } else {
        // Sample counts up to 2^17: init is O(n_correction) with the smooth correction (a
        // sum over the samples), so larger ones would only slow the fuzzer; the limits of
        // 2^31 are checked in tests/cpp/test_config.cpp.
        const std::uint32_t v = in.raw<std::uint32_t>() >> (15U + in.byte() % 17U);
        switch (field - kFloating) {
        case 0U: c.n_final = v; break;
        case 1U: c.n_correction = v; break;
        case 2U: c.enforce_passivity = static_cast<std::int32_t>(v % 3U); break;
        case 3U: c.mode = static_cast<std::int32_t>(v % 3U); break;
        default: c.correction = static_cast<std::int32_t>(v % 3U); break;
        }
    }
}

template <typename Io>
bool finite4(const Io (&v)[4])
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]) &&
           std::isfinite(v[3]);
}

template <char V>
void run(Input& in)
{
    using A = Api<V>;
    using Io = typename A::Io;
    typename A::Config c{};
    to_io(paper_config(), c, Io{});
    if (in.byte() % 2U == 0U) c.correction = CS_CORRECTION_SMOOTH;
    const unsigned mutations = in.byte() % 8U;
    for (unsigned i = 0; i < mutations && i < 3U; ++i) mutate<typename A::Config, Io>(c, in);

    alignas(64) static unsigned char storage[1 << 16];
    check(A::size() <= sizeof storage, "storage size");
    typename A::Handle* h = nullptr;
    const cs_status validated = A::validate(&c);
    const cs_status status = A::init(storage, A::size(), &c, &h);
    g_calls += 2U;
    check(validated == status, "cs_validate and cs_init disagree");
    if (status != CS_OK) {
        check(h == nullptr, "failed init must set *out = NULL");
        return;
    }
    const Io u_max[2] = {c.travel.u_max, c.hoist.u_max};
    bool reset_ok = false;
    bool latched = false;
    bool last_faulted = false;
    Io last_x_hat[4] = {};

    // The outcome of one step call: the invariants of the header.
    const auto after_step = [&](cs_status s, const Io* u) {
        if (s == CS_OK) {
            check(!latched, "a step was OK while a fault was latched");
            for (int i = 0; i < 2; ++i) {
                check(std::isfinite(u[i]), "CS_OK with a non-finite output");
                check(std::fabs(double(u[i])) <= double(u_max[i]) * (1.0 + A::kUTolerance) +
                                                     A::kUTolerance,
                      "|u| > u_max");
            }
        } else {
            check(u[0] == Io(0) && u[1] == Io(0), "nonzero output on a non-OK status");
            if (!reset_ok) check(s == CS_ERR_NOT_READY, "a step before reset was not NOT_READY");
        }
        typename A::Signals sig{};
        check(A::signals(h, &sig) == CS_OK, "signals");
        ++g_calls;
        check(finite4(sig.x_hat), "the estimate holds a non-finite value");
        if (s == CS_FAULT) {
            if (latched) {
                check((sig.faults & CS_FAULT_LATCHED) != 0U, "latched fault without LATCHED");
            }
            if (last_faulted) {
                check(std::memcmp(last_x_hat, sig.x_hat, sizeof last_x_hat) == 0,
                      "a fault changed the estimate");
            }
            std::memcpy(last_x_hat, sig.x_hat, sizeof last_x_hat);
            latched = true;
            last_faulted = true;
        } else if (latched) {
            check(s != CS_OK, "latch cleared without reset");
        } else {
            last_faulted = false;
        }
    };

    for (int op = 0; op < 512 && !in.empty(); ++op) {
        const std::uint8_t kind = in.byte();
        switch (kind % 8U) {
        case 0: {  // reset: mostly plausible, sometimes anything
            const bool good = kind < 128U;
            const Io x0 = good ? Io(in.byte()) * Io(0.01) : in.value<Io>();
            const Io l0 = good ? Io(0.3) : in.value<Io>();
            const cs_status s = A::reset(h, x0, l0);
            ++g_calls;
            if (s == CS_OK) {
                reset_ok = true;
                latched = false;
                last_faulted = false;
            }
            break;
        }
        case 1: {
            const Io x = in.value<Io>();
            const Io l = in.value<Io>();
            const int zone = static_cast<int>(static_cast<std::int8_t>(in.byte())) % 4;
            A::start_move(h, x, l, zone);
            ++g_calls;
            break;
        }
        case 2:
        case 3:
        case 4: {  // step: plausible measurements most of the time
            Io y[3];
            for (Io& v : y) v = in.value<Io>();
            Io u[2] = {Io(7), Io(7)};
            const cs_status s = A::step(h, y[0], y[1], y[2], u);
            ++g_calls;
            after_step(s, u);
            break;
        }
        case 5: {
            const std::size_t n = in.byte() % 8U;
            Io y[3 * 8];
            Io u[2 * 8];
            for (std::size_t i = 0; i < 3U * n; ++i) y[i] = in.value<Io>();
            for (Io& v : u) v = Io(7);
            std::size_t done = 99U;
            const cs_status s = A::step_many(h, y, n, u, &done);
            ++g_calls;
            check(done <= n, "step_many: done > n");
            for (std::size_t i = 0; i < done; ++i) {
                const bool last = i + 1U == done;
                after_step(last ? s : CS_OK, u + 2U * i);
            }
            break;
        }
        case 6: {
            typename A::Reference r{};
            for (Io& v : r.x_r) v = in.value<Io>();
            for (Io& v : r.a_r) v = in.value<Io>();
            r.phase = static_cast<std::int8_t>(in.byte()) % 4;
            r.swing_damping = static_cast<std::int8_t>(in.byte()) % 3;
            Io y[3];
            for (Io& v : y) v = in.value<Io>();
            Io u[2] = {Io(7), Io(7)};
            const cs_status s = A::step_with_reference(h, &r, y[0], y[1], y[2], u);
            ++g_calls;
            if (s != CS_ERR_BUSY && s != CS_ERR_MOVE) {
                after_step(s, u);
            } else {
                check(u[0] == Io(0) && u[1] == Io(0), "nonzero output on a refused reference");
            }
            break;
        }
        default: {  // a handle of another variant must be refused
            double u[2] = {7.0, 7.0};
            if (V != 'd') {
                check(cs_step_d(reinterpret_cast<cs_controller_d*>(h), 0.0, 0.3, 0.0, u) ==
                          CS_ERR_NOT_READY,
                      "a foreign handle was accepted");
            } else {
                check(cs_step_q(reinterpret_cast<cs_controller_q*>(h), 0.0, 0.3, 0.0, u) ==
                          CS_ERR_NOT_READY,
                      "a foreign handle was accepted");
            }
            ++g_calls;
            break;
        }
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***)
{
    std::atexit(report);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    Input in{data, size};
    switch (in.byte() % 3U) {
    case 0: run<'d'>(in); break;
    case 1: run<'f'>(in); break;
    default: run<'q'>(in); break;
    }
    return 0;
}

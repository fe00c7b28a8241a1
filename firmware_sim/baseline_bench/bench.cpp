// Instructions per step of the baseline controllers on a Cortex-M4F (float), beside the
// paper's controller, under qemu-system-arm -icount shift=0 (one instruction = 1 ns).
//
// SysTick free-runs on the processor clock (no interrupt); a loop of exactly 100
// instructions run 1100 and 100 times calibrates ticks per 100 000 instructions (as the
// firmware's budget method, firmware_sim/README.md). Each figure is the mean over kSteps
// steps of a trip-1-like move, the loop glue and the baseline's reference included: an upper
// bound of the step. Output: one line "name instructions" per controller on semihosting.
#include <cstdint>

#include "crane_servo/baselines/baselines.hpp"
#include "crane_servo/c_config.hpp"
#include "crane_servo/servo_controller.hpp"
#include "crane_servo_gains.h"
#include "semihosting.h"

extern "C" void hal_exit(int status) __attribute__((noreturn));
extern "C" void hal_exit(int status)
{
    sh_exit(status);
    for (;;) {
    }
}

namespace {

namespace bl = crane_servo::baselines;
using S = float;
using Controller = crane_servo::ServoController<S>;

#define SYST_CSR (*(volatile std::uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile std::uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile std::uint32_t*)0xE000E018u)

constexpr int kSteps = 200;

std::uint32_t now() { return SYST_CVR; }
std::uint32_t elapsed(std::uint32_t start, std::uint32_t end) { return (start - end) & 0xFFFFFFu; }

// 98 nop + subs + bne = 100 instructions per iteration
__attribute__((noinline)) void calib_loop(std::uint32_t n)
{
    __asm__ volatile(
        "1:\n\t"
        ".rept 98\n\tnop\n\t.endr\n\t"
        "subs %0, %0, #1\n\t"
        "bne 1b\n\t"
        : "+l"(n)
        :
        : "cc");
}

std::uint32_t calibrate()
{
    std::uint32_t t0 = now();
    calib_loop(1100U);
    const std::uint32_t long_run = elapsed(t0, now());
    t0 = now();
    calib_loop(100U);
    return long_run - elapsed(t0, now());  // ticks of 100 000 instructions
}

struct Converted {
    crane_servo::Config<S> config{};
    const char* refused = nullptr;
};
constexpr Converted convert_gains()
{
    Converted r{};
    r.refused = crane_servo::convert_config(crane_servo::from_c(crane_servo_gains_d), r.config);
    return r;
}
constexpr Converted kConverted = convert_gains();
static_assert(kConverted.refused == nullptr, "gains header does not convert to float");
constexpr crane_servo::PreparedConfig<S> kPrepared = crane_servo::prepare(kConverted.config);

Controller g_ctl;
volatile float g_sink;  // keeps the results alive

void put(const char* name, std::uint32_t ticks, std::uint32_t calib)
{
    // instructions = ticks * 100000 / calib / kSteps, in integers
    const std::uint64_t v = (std::uint64_t{ticks} * 100000U / calib + kSteps / 2) / kSteps;
    char line[48];
    int i = 0;
    for (const char* c = name; *c != '\0' && i < 30; ++c) line[i++] = *c;
    line[i++] = ' ';
    char digits[12];
    int n = 0;
    std::uint64_t x = v;
    do {
        digits[n++] = static_cast<char>('0' + x % 10U);
        x /= 10U;
    } while (x != 0U && n < 11);
    while (n > 0) line[i++] = digits[--n];
    line[i++] = '\n';
    line[i] = '\0';
    sh_write0(line);
}

// The reference model's forward Euler (eq 14) of the baselines, both axes.
struct Reference {
    crane_servo::ReferenceSample<S> r{};
    void advance(S ax, S al, S ts)
    {
        auto& st = r.state;
        st.position(0) = st.position(0) + ts * st.velocity(0);
        st.velocity(0) = st.velocity(0) + ts * ax;
        st.position(1) = st.position(1) + ts * st.velocity(1);
        st.velocity(1) = st.velocity(1) + ts * al;
        r.acceleration(0) = ax;
        r.acceleration(1) = al;
    }
};

bl::HoistSchedule<S> trip1_hoist()
{
    bl::HoistSchedule<S> h{};
    h.l0 = 0.25f;
    h.plan = bl::plan_lspb(-0.20f, 0.05f, 0.1f, 0.01f);
    return h;
}

std::uint32_t time_paper()
{
    g_ctl.reset(0.05f, 0.25f);
    g_ctl.start_move(0.5f, 0.05f, crane_servo::HoistZone::kAccelerating);
    crane_servo::Axes<S> u;
    const std::uint32_t t0 = now();
    for (int k = 0; k < kSteps; ++k) {
        g_ctl.step(0.05f + 1e-5f * S(k), 0.25f - 1e-5f * S(k), 1e-3f, u);
    }
    const std::uint32_t t = elapsed(t0, now());
    g_sink = u(0);
    return t;
}

std::uint32_t time_shaped(bl::ShaperKind kind, bool follow)
{
    bl::ShapedTravelProfile<S>::Settings s{};
    s.kind = kind;
    s.follow_rope = follow;
    s.accel_max = 0.0225f;
    s.speed_max = 0.09f;
    s.gravity = 9.81f;
    s.ts = 0.01f;
    s.n_final = 900;
    static bl::ShapedTravelProfile<S> profile;
    if (!profile.plan(s, 0.45f, trip1_hoist())) return 0U;
    g_ctl.reset(0.05f, 0.25f);
    Reference ref{};
    ref.r.state.position << 0.05f, 0.25f;
    ref.r.phase = crane_servo::Phase::kMotion;
    const auto hoist = trip1_hoist();
    crane_servo::Axes<S> u;
    const std::uint32_t t0 = now();
    for (int k = 0; k < kSteps; ++k) {
        const S ax = profile.next();
        ref.r.acceleration(0) = ax;
        ref.r.acceleration(1) = hoist.plan.acceleration(k);
        g_ctl.step_with_reference(ref.r, 0.05f + 1e-5f * S(k), 0.25f - 1e-5f * S(k), 1e-3f, u);
        ref.advance(ax, hoist.plan.acceleration(k), 0.01f);
    }
    const std::uint32_t t = elapsed(t0, now());
    g_sink = u(0);
    return t;
}

std::uint32_t time_lqr()
{
    static bl::LqrTable<S, 16> table;
    table.count = 16;
    for (int i = 0; i < 16; ++i) {
        table.length[i] = 0.02f + 0.04f * S(i);
        table.a[i].setIdentity();
        table.b[i] << 0.0f, 0.0017f, 0.0f, -0.01f;
        table.k[i] << 2000.0f, 300.0f, -400.0f, 20.0f;
        table.l[i].setConstant(0.1f);
    }
    bl::TravelConstants<S> c{};
    c.phi = 69.0f;
    c.gamma = 5.7f;
    c.lambda = 714.0f;
    c.alpha1 = 0.0023f;
    c.alpha2 = 0.0021f;
    c.u_max = 24.0f;
    c.ts = 0.01f;
    static bl::LqrTravel<S, 16> lqr;
    lqr.configure(table, c);
    lqr.reset(0.05f);
    // the hoist on the paper's loop: the paper's step on the same reference (its travel
    // output unused), so the figure is an upper bound of LQR travel + paper hoist
    g_ctl.reset(0.05f, 0.25f);
    Reference ref{};
    ref.r.state.position << 0.05f, 0.25f;
    ref.r.phase = crane_servo::Phase::kMotion;
    crane_servo::Axes<S> u;
    S sum = 0.0f;
    const std::uint32_t t0 = now();
    for (int k = 0; k < kSteps; ++k) {
        const S y_l = 0.25f - 1e-5f * S(k);
        const auto o = lqr.step(ref.r.state.position(0), ref.r.state.velocity(0), 0.0225f,
                                0.05f + 1e-5f * S(k), y_l, 1e-3f);
        g_ctl.step_with_reference(ref.r, 0.05f + 1e-5f * S(k), y_l, 1e-3f, u);
        sum += o.u + u(1);
        ref.advance(0.0225f, -0.05f, 0.01f);
    }
    const std::uint32_t t = elapsed(t0, now());
    g_sink = sum;
    return t;
}

std::uint32_t time_pid()
{
    bl::PidGains<S> g{};
    g.kp_x = 12.5f;
    g.kp_v = 134.0f;
    g.ki_ts = 17.2f;
    g.alpha = 0.5f;
    g.u_max = 24.0f;
    g.ts = 0.01f;
    static bl::PidAxis<S> tx;
    static bl::PidAxis<S> hl;
    tx.set_gains(g);
    hl.set_gains(g);
    tx.reset();
    hl.reset(-0.98f);
    Reference ref{};
    ref.r.state.position << 0.05f, 0.25f;
    S sum = 0.0f;
    const std::uint32_t t0 = now();
    for (int k = 0; k < kSteps; ++k) {
        const auto ox = tx.step(ref.r.state.position(0), ref.r.state.velocity(0),
                                0.05f + 1e-5f * S(k));
        const auto ol = hl.step(ref.r.state.position(1), ref.r.state.velocity(1),
                                0.25f - 1e-5f * S(k));
        sum += ox.u + ol.u;
        ref.advance(0.0225f, -0.05f, 0.01f);
    }
    const std::uint32_t t = elapsed(t0, now());
    g_sink = sum;
    return t;
}

}  // namespace

int main(int, char**)
{
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 0x5u;  // enable, processor clock, no interrupt
    if (g_ctl.configure(kPrepared) != crane_servo::ConfigStatus::kOk) return 2;
    const std::uint32_t calib = calibrate();
    put("paper", time_paper(), calib);
    put("zv", time_shaped(bl::ShaperKind::kZv, false), calib);
    put("zvd", time_shaped(bl::ShaperKind::kZvd, false), calib);
    put("zv-rope", time_shaped(bl::ShaperKind::kZv, true), calib);
    put("zvd-rope", time_shaped(bl::ShaperKind::kZvd, true), calib);
    put("lqr", time_lqr(), calib);
    put("pid", time_pid(), calib);
    return 0;
}

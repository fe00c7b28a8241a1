// The fixed-point LSPB plan (lspb.hpp: integer arithmetic at start_move, LspbConstants derived at
// configuration time) against the plans it must reproduce: the double controller's (Lspb<double>
// on the double limits and distance) and the former fixed plan in double on the stored values
// (reference_plan() below). Same sample counts N_b, N_c for the paper's moves and a sweep of
// distances / limits / sample times; a within 1 LSB of the double value; the reference model
// lands on the distance within the landing bound of test_fixed_controller.cpp.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "crane_servo/servo.hpp"
#include "paper_config.hpp"

namespace {

using crane_servo::Axes;
using crane_servo::Config;
using crane_servo::HoistZone;
using crane_servo::Lspb;
using crane_servo::PaperFixed;
using crane_servo::ServoController;
using crane_servo::Status;
using Q = crane_servo::Numerics<PaperFixed>;
namespace lspb = crane_servo::lspb;

constexpr double kLandingBound = 1e-6;  // as test_fixed_controller.cpp [m]

struct Plan {
    bool ok;
    std::uint32_t n_b;
    std::uint32_t n_c;
    double accel;
};

// The fixed-point plan as it was before it became integer-only: the double formulas on the
// exact stored values, ceil with the relative tolerance 1e-6, a rounded once to its format.
Plan reference_plan(Q::Position d_q, Q::Acceleration a_q, Q::Velocity v_q, Q::Time ts_q,
                    std::uint32_t max_samples)
{
    using T = crane_servo::detail::FloatingScalarTraits<double>;
    const double distance = d_q.to_double();
    const double accel_max = a_q.to_double();
    const double speed_max = v_q.to_double();
    const double ts = ts_q.to_double();
    const double magnitude = std::fabs(distance);
    std::uint32_t n_b = T::ceil_count(speed_max / (accel_max * ts), 1e-6);
    if (n_b < 1U) n_b = 1U;
    const std::uint32_t n_total = T::ceil_count(magnitude / (speed_max * ts), 1e-6);
    const std::uint32_t n_c = n_total > n_b ? n_total - n_b : 0U;
    if (n_c == 0U) {
        n_b = T::ceil_count(std::sqrt(magnitude / (accel_max * ts * ts)), 1e-6);
        if (n_b < 1U) n_b = 1U;
    }
    if (2U * std::uint64_t{n_b} + n_c > max_samples) return {false, 0U, 0U, 0.0};
    const double a = distance / (double(n_b) * ts) / (double(n_b + n_c) * ts);
    return {true, n_b, n_c, Q::Acceleration(a).to_double()};
}

Plan double_plan(double d, double a, double v, double ts, std::uint32_t max_samples)
{
    Lspb<double> p;
    if (!p.plan(d, a, v, ts, max_samples)) return {false, 0U, 0U, 0.0};
    return {true, p.blend_samples(), p.cruise_samples(), p.accel()};
}

Plan fixed_plan(Q::Position d, Q::Acceleration a, Q::Velocity v, Q::Time ts,
                std::uint32_t max_samples, Lspb<PaperFixed>* out = nullptr)
{
    Lspb<PaperFixed> p;
    const auto k = crane_servo::lspb_constants<PaperFixed>(a, v, ts);
    if (!p.plan(d, k, max_samples)) return {false, 0U, 0U, 0.0};
    if (out != nullptr) *out = p;
    return {true, p.blend_samples(), p.cruise_samples(), p.accel().to_double()};
}

// Forward-Euler double integration of the profile (N_b, N_c, a) by the controller's own
// reference model (fixed point): |position - D| at the end.
double landing_error(std::uint32_t n_b, std::uint32_t n_c, Q::Acceleration a, Q::Time ts,
                     Q::Position distance)
{
    crane_servo::ReferenceModel<PaperFixed> rm;
    rm.configure(ts);
    rm.reset(Axes<Q::Position>(Q::Position(0.0), Q::Position(0.0)));
    const Q::Acceleration zero(0.0);
    for (std::uint32_t j = 0; j < 2U * n_b + n_c; ++j) {
        const Q::Acceleration a_j = j < n_b ? a : (j < n_b + n_c ? zero : -a);
        rm.update(Axes<Q::Acceleration>(a_j, zero));
    }
    EXPECT_EQ(rm.state().velocity(0).raw(), 0);
    return std::fabs(rm.state().position(0).to_double() - distance.to_double());
}

// The distances of the sweep: a grid, the paper's, exact multiples of the cruise step
// speed_max Ts (N_total an integer in exact arithmetic) and of the triangle's accel_max Ts^2 n^2,
// and pseudo-random ones; both signs.
std::vector<double> sweep_distances(double accel, double speed, double ts)
{
    std::vector<double> d = {0.0, 0.45, 0.2, 0.25, 0.05, 0.5, 1e-9, 2e-9, 1e-6, 3.9};
    for (int i = 1; i <= 300; ++i) d.push_back(0.0125 * i);
    for (int n = 1; n <= 2000; n = n * 3 / 2 + 1) d.push_back(speed * ts * n);
    for (int n = 1; n <= 2000; n = n * 3 / 2 + 1) d.push_back(accel * ts * ts * n * n);
    std::uint32_t s = 12345U;
    for (int i = 0; i < 100; ++i) {
        s = s * 1664525U + 1013904223U;
        d.push_back(3.9 * (s >> 8) / double(1U << 24));
    }
    std::vector<double> both;
    for (double v : d) {
        if (v >= 3.99) continue;  // Position holds |x| < 4
        both.push_back(v);
        both.push_back(-v);
    }
    return both;
}

TEST(LspbFixed, SweepPlansTheCountsOfTheDoublePlans)
{
    crane_servo::reset_fixed_saturation_count();
    const double tss[] = {0.01, 0.005, 0.002, 0.02, 0.001};
    const double accels[] = {0.0225, 0.05, 0.1, 0.25, 0.9};
    const double speeds[] = {0.09, 0.1, 0.2, 0.45, 0.9};
    constexpr std::uint32_t kMaxSamples = 0x7FFFFFFEU;
    const Q::Acceleration lsb = Q::Acceleration::epsilon();
    long cases = 0;
    long landed = 0;
    long same_as_double = 0;
    long in_band = 0;
    long accel_off_by_one = 0;
    double worst_landing = 0.0;
    for (double ts : tss) {
        for (double accel : accels) {
            for (double speed : speeds) {
                const Q::Time ts_q(ts);
                const Q::Acceleration a_q(accel);
                const Q::Velocity v_q(speed);
                for (double d : sweep_distances(accel, speed, ts)) {
                    const Q::Position d_q(d);
                    Lspb<PaperFixed> profile;
                    const Plan q = fixed_plan(d_q, a_q, v_q, ts_q, kMaxSamples, &profile);
                    const Plan r = reference_plan(d_q, a_q, v_q, ts_q, kMaxSamples);
                    const Plan x = double_plan(d, accel, speed, ts, kMaxSamples);
                    ++cases;
                    ASSERT_TRUE(q.ok && r.ok && x.ok) << d;
                    ASSERT_EQ(q.n_b, r.n_b) << "d " << d << " a " << accel << " v " << speed
                                            << " ts " << ts;
                    ASSERT_EQ(q.n_c, r.n_c) << "d " << d << " a " << accel << " v " << speed
                                            << " ts " << ts;
                    // The double controller plans the decimal distance: the same counts
                    // wherever Position holds it to 1e-7 (|D| >~ 20 um; below, the rounding
                    // of D to its LSB 1.9e-9 m alone exceeds the count tolerance 1e-6).
                    // And where no ratio of the plan lies within (1e-9, 1e-6] relative above
                    // an integer: there the documented tolerances differ (1e-6 in fixed point,
                    // 1e-9 in double), in the former fixed plan as in this one.
                    const auto band = [](double v) {
                        const double f = v - std::floor(v);
                        return v >= 1.0 && f > 1e-9 * v && f <= 1.1e-6 * v;
                    };
                    const double m = std::fabs(d);
                    const bool tolerance_band = band(speed / (accel * ts)) ||
                                                band(m / (speed * ts)) ||
                                                band(std::sqrt(m / (accel * ts * ts)));
                    if (tolerance_band) ++in_band;
                    if (!tolerance_band && std::fabs(d_q.to_double() - d) <= 1e-7 * m) {
                        ASSERT_EQ(q.n_b, x.n_b) << "d " << d << " a " << accel << " v " << speed
                                                << " ts " << ts;
                        ASSERT_EQ(q.n_c, x.n_c) << "d " << d << " a " << accel << " v " << speed
                                                << " ts " << ts;
                        ++same_as_double;
                    }
                    ASSERT_LE(std::fabs(q.accel - r.accel), lsb.to_double()) << d;
                    if (q.accel != r.accel) ++accel_off_by_one;
                    // |a| <= accel_max up to the count tolerance and the stored roundings.
                    if (std::fabs(d) >= 1e-3) {
                        ASSERT_LE(std::fabs(q.accel), a_q.to_double() * (1.0 + 1e-5)) << d;
                    }
                    // Landing: within the bound of the paper's trips for a move that fits
                    // the paper's n_final = 900; a longer one within the rounding the Euler
                    // steps accumulate (0.5 LSB of position and of velocity a step) plus 1 LSB
                    // of a (N_b (N_b + N_c) Ts^2 LSB of position).
                    if (profile.duration() <= 5000U && cases % 11 == 0) {
                        const double e = landing_error(q.n_b, q.n_c, profile.accel(), ts_q, d_q);
                        const double n = profile.duration();
                        const double bound =
                            0.5 * Q::Position::epsilon().to_double() * (n + 2.0) +
                            0.5 * Q::Velocity::epsilon().to_double() * q.n_b * n * ts +
                            lsb.to_double() * double(q.n_b) * double(q.n_b + q.n_c) * ts * ts;
                        ASSERT_LE(e, bound) << d;
                        if (profile.duration() <= 900U) {
                            worst_landing = std::fmax(worst_landing, e);
                            ASSERT_LT(e, kLandingBound) << d;
                        }
                        ++landed;
                    }
                }
            }
        }
    }
    std::printf("fixed LSPB sweep: %ld plans, counts as the former fixed plan in all, as the "
                "double controller in all %ld checked (%ld in the tolerance band); a off by 1 LSB "
                "from the former plan in %ld; %ld landings, worst %.3e m (<= 900 samples)\n",
                cases, same_as_double, in_band, accel_off_by_one, landed, worst_landing);
    EXPECT_EQ(crane_servo::fixed_saturation_count(), 0U);
}

TEST(LspbFixed, RefusalAndSaturationAsTheDoublePlan)
{
    const Q::Time ts(0.01);
    const Q::Acceleration a(0.0225);
    const Q::Velocity v(0.09);
    // Table III travel: 900 samples exactly fit, 0.46 m does not.
    EXPECT_TRUE(fixed_plan(Q::Position(0.45), a, v, ts, 900U).ok);
    EXPECT_FALSE(fixed_plan(Q::Position(0.46), a, v, ts, 900U).ok);
    // The extremes of the formats: the counts saturate at 2^31 - 1 as in the double plan.
    const Q::Velocity v_min = Q::Velocity::epsilon();
    const Q::Acceleration a_min = Q::Acceleration::epsilon();
    const Q::Time ts_min = Q::Time::epsilon();
    const Q::Position d_max = Q::Position::max();
    struct Case {
        Q::Position d;
        Q::Acceleration a;
        Q::Velocity v;
        Q::Time ts;
    };
    const Case cases[] = {
        {d_max, a_min, v_min, ts_min},     {d_max, a_min, v, ts},
        {d_max, a, v_min, ts},             {Q::Position::epsilon(), a_min, v_min, ts_min},
        {Q::Position::epsilon(), a, v, ts},
        {-d_max, Q::Acceleration::max(), Q::Velocity::max(), ts_min},
        {d_max, Q::Acceleration::max(), Q::Velocity::max(), Q::Time::max()},
        {Q::Position::epsilon(), Q::Acceleration::max(), Q::Velocity::max(), Q::Time::max()},
    };
    for (const Case& c : cases) {
        for (std::uint32_t max_samples : {900U, 0x7FFFFFFEU, 0xFFFFFFFFU}) {
            Lspb<PaperFixed> p;
            const Plan q = fixed_plan(c.d, c.a, c.v, c.ts, max_samples, &p);
            const Plan r = reference_plan(c.d, c.a, c.v, c.ts, max_samples);
            ASSERT_EQ(q.ok, r.ok) << c.d.to_double() << " " << c.v.to_double();
            if (!q.ok) continue;
            EXPECT_EQ(q.n_b, r.n_b);
            EXPECT_EQ(q.n_c, r.n_c);
            EXPECT_LE(std::fabs(q.accel - r.accel), Q::Acceleration::epsilon().to_double());
        }
    }
}

// The integer helpers against 128-bit references.
TEST(LspbFixed, IntegerHelpersAreExact)
{
    __extension__ typedef unsigned __int128 U128;
    std::uint64_t s = 0x9E3779B97F4A7C15ULL;
    const auto next = [&s]() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        return s;
    };
    for (int i = 0; i < 200000; ++i) {
        const std::uint32_t n = static_cast<std::uint32_t>(next() >> 33);  // < 2^31
        const lspb::Scaled k{static_cast<std::uint32_t>(next() | 0x80000000ULL),
                             static_cast<int>(next() % 140) - 70};
        const std::uint64_t cap = (i % 2 == 0) ? lspb::kMaxCount : (std::uint64_t{1} << 62);
        // ceil(n m 2^-shift), saturated.
        const U128 p = U128(n) * k.mantissa;
        U128 want = 0;
        if (k.shift >= 0) {
            want = (p + ((U128(1) << k.shift) - 1)) >> k.shift;  // shift <= 69
        } else if (-k.shift >= 64) {
            want = p != 0 ? U128(cap) : 0;
        } else {
            want = p << (-k.shift);  // < 2^127
        }
        if (want > cap) want = cap;
        ASSERT_EQ(lspb::ceil_scaled(n, k, cap), static_cast<std::uint64_t>(want)) << i;
        // round(p 2^-shift / w), saturated.
        const std::uint64_t w = (next() >> (2 + next() % 62)) + 1U;  // (0, 2^62]
        const int sh = static_cast<int>(next() % 100) - 40;
        const std::uint64_t pp = static_cast<std::uint64_t>(p);
        const std::uint64_t qcap = std::uint64_t{1} << 31;
        std::uint64_t got = lspb::round_scaled_quotient(pp, sh, w, qcap);
        // Reference: 2 p 2^-sh / w, rounded half up, in 128 bits where it fits.
        U128 num = U128(pp);
        U128 den = U128(w);
        if (sh >= 0) {
            den <<= sh;  // < 2^122
        } else {
            num <<= -sh;  // < 2^104
        }
        U128 r = (2 * num + den) / (2 * den);
        if (r > qcap) r = qcap;
        ASSERT_EQ(got, static_cast<std::uint64_t>(r)) << i << " sh " << sh << " w " << w;
    }
    for (std::uint64_t m : {0ULL, 1ULL, 2ULL, 3ULL, 4ULL, 5ULL, 15ULL, 16ULL, 17ULL,
                            (1ULL << 62) - 1ULL, 1ULL << 62, 4611686014132420609ULL}) {
        const std::uint64_t r = lspb::ceil_sqrt(m);
        EXPECT_GE(U128(r) * r, U128(m)) << m;
        if (r > 0) {
            EXPECT_LT(U128(r - 1) * (r - 1), U128(m)) << m;
        }
    }
    for (std::uint64_t i = 0; i < 100000; ++i) {
        const std::uint64_t m = next() >> 2;
        const std::uint64_t r = lspb::ceil_sqrt(m);
        ASSERT_GE(U128(r) * r, U128(m)) << m;
        ASSERT_LT(U128(r - 1) * (r - 1), U128(m)) << m;
    }
    // scaled(): 32 significant bits, rounded.
    for (double v : {1.0, 3.0, 1e-20, 1e20, 0.0225, 333.33, 40000.0, 4294967295.9}) {
        const lspb::Scaled k = lspb::scaled(v);
        EXPECT_GE(k.mantissa, 0x80000000U);
        EXPECT_NEAR(std::ldexp(double(k.mantissa), -k.shift) / v, 1.0, 2.33e-10) << v;  // 2^-32
    }
    EXPECT_EQ(lspb::scaled(0.0).mantissa, 0U);
    EXPECT_EQ(lspb::ceil_count(400.0000001), 400U);
    EXPECT_EQ(lspb::ceil_count(0.09 / (0.0225 * 0.01)), 400U);
    EXPECT_EQ(lspb::ceil_count(400.5), 401U);
    EXPECT_EQ(lspb::ceil_count(1e30), lspb::kMaxCount);
    EXPECT_EQ(lspb::ceil_count(0.0), 0U);
}

// The paper's four trips (Table III, out and back twice, hoist accelerating then decelerating)
// through both controllers on the ideal plant: the fixed controller plans every move with the
// double controller's counts.
TEST(LspbFixed, PaperTripsPlanTheDoubleControllersCounts)
{
    const Config<double> c = crane_servo_test::paper_config_double();
    Config<PaperFixed> cq;
    ASSERT_EQ(crane_servo::convert_config(c, cq), nullptr);
    ServoController<double> d;
    ServoController<PaperFixed> q;
    ASSERT_EQ(d.configure(c), crane_servo::ConfigStatus::kOk);
    ASSERT_EQ(q.configure(cq), crane_servo::ConfigStatus::kOk);
    const double start[2] = {0.05, 0.25};
    const double final[2] = {0.50, 0.05};
    crane_servo_test::LinearPlant<double> plant_d(c, start[0], start[1]);
    crane_servo_test::LinearPlant<double> plant_q(c, start[0], start[1]);
    ASSERT_EQ(d.reset(start[0], start[1]), Status::kOk);
    ASSERT_EQ(q.reset(Q::Position(start[0]), Q::Position(start[1])), Status::kOk);
    for (int trip = 0; trip < 4; ++trip) {
        const double* to = trip % 2 == 0 ? final : start;
        const HoistZone zone = trip % 2 == 0 ? HoistZone::kAccelerating : HoistZone::kDecelerating;
        const Axes<Q::Position> from_q = q.reference().position;
        const Axes<Q::Position> to_q{Q::Position{to[0]}, Q::Position{to[1]}};
        ASSERT_EQ(d.start_move(to[0], to[1], zone), Status::kOk);
        ASSERT_EQ(q.start_move(to_q(0), to_q(1), zone), Status::kOk);
        const auto& sd = d.sequencer();
        const auto& sq = q.sequencer();
        const Lspb<double>* pd[2] = {&sd.travel_profile(), &sd.hoist_profile()};
        const Lspb<PaperFixed>* pq[2] = {&sq.travel_profile(), &sq.hoist_profile()};
        for (int axis = 0; axis < 2; ++axis) {
            EXPECT_EQ(pq[axis]->blend_samples(), pd[axis]->blend_samples()) << trip << axis;
            EXPECT_EQ(pq[axis]->cruise_samples(), pd[axis]->cruise_samples()) << trip << axis;
            EXPECT_EQ(pq[axis]->start(), pd[axis]->start()) << trip << axis;
            // a: within 1 LSB of the former double plan on the same stored distance, and of
            // the double controller's up to the fixed reference's landing (~1e-7 m of D).
            const auto lim = axis == 0 ? cq.travel : cq.hoist;
            const Plan r = reference_plan(Q::Position(to_q(axis) - from_q(axis)), lim.accel_max,
                                          lim.speed_max, cq.ts, cq.n_final);
            ASSERT_TRUE(r.ok);
            EXPECT_EQ(pq[axis]->blend_samples(), r.n_b) << trip << axis;
            EXPECT_EQ(pq[axis]->cruise_samples(), r.n_c) << trip << axis;
            EXPECT_LE(std::fabs(pq[axis]->accel().to_double() - r.accel),
                      Q::Acceleration::epsilon().to_double())
                << trip << axis;
            EXPECT_NEAR(pq[axis]->accel().to_double() / pd[axis]->accel(), 1.0, 1e-6)
                << trip << axis;
        }
        // Table III: travel N_b = 400, N_c = 100; hoist N_b = 200, N_c = 0.
        EXPECT_EQ(pq[0]->blend_samples(), 400U);
        EXPECT_EQ(pq[0]->cruise_samples(), 100U);
        EXPECT_EQ(pq[1]->blend_samples(), 200U);
        EXPECT_EQ(pq[1]->cruise_samples(), 0U);
        for (std::uint32_t j = 0; j < c.n_final + c.n_correction; ++j) {
            Axes<double> ud;
            Axes<Q::Voltage> uq;
            ASSERT_EQ(d.step(plant_d.state.position(0), plant_d.state.position(1), 0.0, ud),
                      Status::kOk);
            ASSERT_EQ(q.step(Q::Position(plant_q.state.position(0)),
                             Q::Position(plant_q.state.position(1)), Q::Angle(0.0), uq),
                      Status::kOk);
            const Axes<double> uqd(uq(0).to_double(), uq(1).to_double());
            const auto& fq = q.signals().fd_hat;
            plant_d.update(ud, d.signals().fd_hat);
            plant_q.update(uqd, Axes<double>(fq(0).to_double(), fq(1).to_double()));
        }
        EXPECT_NEAR(q.reference().position(0).to_double(), to[0], kLandingBound);
        EXPECT_NEAR(q.reference().position(1).to_double(), to[1], kLandingBound);
    }
}

// prepare() derives the plan constants at compile time (what the firmware links).
TEST(LspbFixed, PlanConstantsAreAConstantExpression)
{
    constexpr auto k = crane_servo::lspb_constants<PaperFixed>(
        Q::Acceleration(0.0225), Q::Velocity(0.09), Q::Time(0.01));
    static_assert(k.blend_samples == 400U, "N_b of Table III travel");
    static_assert(k.cruise.mantissa >= 0x80000000U && k.accel.mantissa >= 0x80000000U,
                  "normalised");
    Lspb<PaperFixed> p;
    ASSERT_TRUE(p.plan(Q::Position(0.45), k, 900U));
    EXPECT_EQ(p.blend_samples(), 400U);
    EXPECT_EQ(p.cruise_samples(), 100U);
    EXPECT_NEAR(p.accel().to_double(), 0.0225, 1e-9);
}

}  // namespace

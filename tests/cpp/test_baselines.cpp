// The baselines' C++ parts (include/crane_servo/baselines/): each one's defining property.
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "crane_servo/baselines/baselines.hpp"

namespace {

namespace bl = crane_servo::baselines;

constexpr double kG = 9.81;
constexpr double kTs = 0.01;

// Swing amplitude a linear pendulum l theta'' + g theta = -x'' keeps after the zero-order-
// held accelerations (exact discretisation), from rest.
double residual(const std::vector<double>& accel, double rope)
{
    const double w = std::sqrt(kG / rope);
    const double c = std::cos(w * kTs);
    const double s = std::sin(w * kTs);
    double th = 0.0;
    double om = 0.0;
    for (double a : accel) {
        const double th1 = c * th + s / w * om - (1.0 - c) / (w * w) / rope * a;
        const double om1 = -w * s * th + c * om - s / w / rope * a;
        th = th1;
        om = om1;
    }
    return std::hypot(th, om / w);
}

std::vector<double> lspb(double distance)
{
    const auto p = bl::plan_lspb(distance, 0.0225, 0.09, kTs);
    std::vector<double> out;
    for (std::int64_t j = 0; j < p.total(); ++j) out.push_back(p.acceleration(j));
    return out;
}

std::vector<double> shape(const bl::Shaper<double>& s, const std::vector<double>& a)
{
    std::vector<double> out(a.size() + static_cast<std::size_t>(s.span()), 0.0);
    for (int i = 0; i < s.count; ++i) {
        for (std::size_t j = 0; j < a.size(); ++j) out[j + s.delay[i]] += s.weight[i] * a[j];
    }
    return out;
}

class ShaperTest : public ::testing::TestWithParam<double> {};

TEST_P(ShaperTest, ShapedLspbLeavesNoResidualVibrationAtTheDesignFrequency)
{
    const double rope = GetParam();
    for (auto kind : {bl::ShaperKind::kZv, bl::ShaperKind::kZvd}) {
        bl::Shaper<double> s{};
        ASSERT_TRUE(bl::design_shaper(kind, rope, kG, kTs, s));
        const auto a = lspb(0.1);
        // scale: the swing one sample of the peak acceleration leaves
        const double scale = residual({0.0225}, rope);
        // zero to rounding (measured ~1e-17 rad against 1e-4 rad)
        EXPECT_LT(residual(shape(s, a), rope), 1e-12 * scale);
        EXPECT_GT(residual(a, rope), 3.0 * scale);  // unshaped: a real swing (6-80x)
    }
}

TEST_P(ShaperTest, WeightsArePositiveSumToOneAndSpanTheHalfPeriod)
{
    const double rope = GetParam();
    const double period = 2.0 * 3.14159265358979323846 * std::sqrt(rope / kG) / kTs;
    const auto m = static_cast<std::int32_t>(std::floor(period / 2.0));
    for (auto kind : {bl::ShaperKind::kZv, bl::ShaperKind::kZvd}) {
        bl::Shaper<double> s{};
        ASSERT_TRUE(bl::design_shaper(kind, rope, kG, kTs, s));
        double sum = 0.0;
        for (int i = 0; i < s.count; ++i) {
            EXPECT_GT(s.weight[i], 0.0);
            sum += s.weight[i];
        }
        EXPECT_NEAR(sum, 1.0, 1e-12);
        EXPECT_EQ(s.span(), kind == bl::ShaperKind::kZv ? m + 1 : 2 * m + 2);
        EXPECT_EQ(s.span(), bl::shaper_span(kind, std::sqrt(kG / rope), kTs));
    }
}

INSTANTIATE_TEST_SUITE_P(Ropes, ShaperTest, ::testing::Values(0.05, 0.25, 0.6));

TEST(Shaper, WholeHalfPeriodGivesTheTwoImpulseZv)
{
    bl::Shaper<double> s{};
    ASSERT_TRUE(bl::design_zv(3.14159265358979323846 / (50 * kTs), kTs, s));
    ASSERT_EQ(s.count, 2);
    EXPECT_EQ(s.delay[1], 50);
    EXPECT_EQ(s.weight[0], 0.5);
    EXPECT_EQ(s.weight[1], 0.5);
}

TEST(Shaper, RefusesAModeTooFastForTheSampling)
{
    bl::Shaper<double> s{};
    EXPECT_FALSE(bl::design_zv(2.0 * 3.14159265358979323846 * 30.0, kTs, s));
    EXPECT_FALSE(bl::design_shaper(bl::ShaperKind::kZv, 0.0, kG, kTs, s));
    EXPECT_FALSE(bl::design_shaper(bl::ShaperKind::kZvd, std::nan(""), kG, kTs, s));
}

TEST(Shaper, FloatBuildShapesToo)
{
    bl::Shaper<float> s{};
    ASSERT_TRUE(bl::design_shaper(bl::ShaperKind::kZvd, 0.25f, 9.81f, 0.01f, s));
    float sum = 0.0f;
    for (int i = 0; i < s.count; ++i) sum += s.weight[i];
    EXPECT_NEAR(sum, 1.0f, 1e-6f);
}

// Trip 1 of the paper: the rope hoisted 0.25 -> 0.05 m in the first 4 s.
bl::HoistSchedule<double> trip1_hoist()
{
    bl::HoistSchedule<double> h{};
    h.l0 = 0.25;
    h.plan = bl::plan_lspb(-0.20, 0.05, 0.1, kTs);
    h.start = 0;
    return h;
}

template <int kMaxSpan = 256>
bool plan(bl::ShapedTravelProfile<double, kMaxSpan>& p, bl::ShaperKind kind, bool follow,
          std::int64_t n_final = 900)
{
    typename bl::ShapedTravelProfile<double, kMaxSpan>::Settings s{};
    s.kind = kind;
    s.follow_rope = follow;
    s.accel_max = 0.0225;
    s.speed_max = 0.09;
    s.gravity = kG;
    s.ts = kTs;
    s.n_final = n_final;
    return p.plan(s, 0.45, trip1_hoist());
}

TEST(ShapedProfile, LandsOnTheTargetAtRestWithinTf)
{
    for (auto kind : {bl::ShaperKind::kZv, bl::ShaperKind::kZvd}) {
        for (bool follow : {false, true}) {
            bl::ShapedTravelProfile<double> p{};
            ASSERT_TRUE(plan(p, kind, follow));
            double x = 0.0;
            double v = 0.0;
            std::vector<double> a;
            for (int j = 0; j < 900; ++j) {
                a.push_back(p.next());
                x = x + kTs * v;
                v = v + kTs * a.back();
            }
            EXPECT_NEAR(x, 0.45, 1e-14);
            EXPECT_NEAR(v, 0.0, 1e-15);
            for (int j = 0; j < 50; ++j) EXPECT_EQ(p.next(), 0.0);  // nothing after t_f
            if (!follow) {
                EXPECT_LT(residual(a, 0.25), 1e-12);  // shaped for the start length
            }
        }
    }
}

TEST(ShapedProfile, FollowingTheRopeStopsWithoutSwingAtTheEndLength)
{
    // the trolley decelerates (from sample 450 on) with the rope at 0.05 m, where trip 1's
    // hoisting ended: the rope-following shaper leaves no swing of that pendulum, the one
    // fixed at the start length (0.25 m) does
    std::vector<double> fixed;
    std::vector<double> follow;
    bl::ShapedTravelProfile<double> pf{};
    bl::ShapedTravelProfile<double> pr{};
    ASSERT_TRUE(plan(pf, bl::ShaperKind::kZv, false));
    ASSERT_TRUE(plan(pr, bl::ShaperKind::kZv, true));
    for (int j = 0; j < 900; ++j) {
        const double f = pf.next();
        const double r = pr.next();
        if (j >= 450) {
            fixed.push_back(f);
            follow.push_back(r);
        }
    }
    const double scale = residual({0.0225}, 0.05);
    EXPECT_LT(residual(follow, 0.05), 1e-12 * scale);  // measured 3e-18 rad
    EXPECT_GT(residual(fixed, 0.05), 3.0 * scale);     // measured 3.1e-3 rad, 10x
}

TEST(ShapedProfile, RefusesASpanBeyondItsRingAndAMoveWithNoRoom)
{
    bl::ShapedTravelProfile<double, 32> small{};
    EXPECT_FALSE(plan(small, bl::ShaperKind::kZvd, false));  // 0.25 m: span 102 > 32
    bl::ShapedTravelProfile<double> p{};
    EXPECT_FALSE(plan(p, bl::ShaperKind::kZvd, false, 50));  // t_f shorter than the shaper
}

bl::PidGains<double> magnitude_optimum(double a, double b)
{
    // pid.py design_pid_axis with a one-sample speed filter: T_sigma = 2 Ts
    const double t_mech = -kTs / std::log(a);
    const double gain = b / (1.0 - a);
    const double t_sigma = 2.0 * kTs;
    bl::PidGains<double> g{};
    g.kp_v = t_mech / (2.0 * gain * t_sigma);
    g.kp_x = 1.0 / (4.0 * t_sigma);
    g.ki_ts = g.kp_v * kTs / t_mech;
    g.alpha = 0.5;
    g.u_max = 24.0;
    g.ts = kTs;
    return g;
}

// The paper's travel axis model (eq 12): a = exp(-B Ts / J), b = K (1 - a) / B.
constexpr double kA = 0.8795015081718721;
constexpr double kB = 0.0017517953121430844;

std::vector<double> pid_step(double step, int n, double* u_peak)
{
    bl::PidAxis<double> pid(magnitude_optimum(kA, kB));
    pid.reset();
    double x = 0.0;
    double v = 0.0;
    std::vector<double> xs;
    *u_peak = 0.0;
    for (int k = 0; k < n; ++k) {
        const auto o = pid.step(step, 0.0, x);
        xs.push_back(x);
        *u_peak = std::fmax(*u_peak, std::fabs(o.u));
        const double x1 = x + kTs * v;
        v = kA * v + kB * o.u;
        x = x1;
    }
    return xs;
}

TEST(PidAxis, StepResponseOnTheLinearModelIsTheMagnitudeOptimum)
{
    double u_peak = 0.0;
    const auto xs = pid_step(1e-3, 400, &u_peak);
    double peak = 0.0;
    int last_outside = 0;
    for (int k = 0; k < 400; ++k) {
        peak = std::fmax(peak, xs[k]);
        if (std::fabs(xs[k] - 1e-3) > 0.02e-3) last_outside = k;
    }
    // magnitude optimum: 4.3 % overshoot, 2 % settling in 8.4 T_eq = 0.34 s (T_eq = 4 Ts);
    // measured 0.8 % and 0.29 s, as the Python twin's test
    EXPECT_LT(peak / 1e-3 - 1.0, 2 * 0.043);
    const double settled = (last_outside + 1) * kTs;
    EXPECT_GT(settled, 0.5 * 0.336);
    EXPECT_LT(settled, 2.0 * 0.336);
    EXPECT_NEAR(xs.back(), 1e-3, 1e-12);
    EXPECT_LT(u_peak, 24.0);
}

TEST(PidAxis, AntiWindupBoundsASaturatedStep)
{
    double u_peak = 0.0;
    const auto xs = pid_step(0.05, 800, &u_peak);
    EXPECT_EQ(u_peak, 24.0);
    double peak = 0.0;
    for (double x : xs) peak = std::fmax(peak, x);
    EXPECT_LT(peak / 0.05 - 1.0, 0.01);  // measured: no overshoot (41 % with a free integral)
    EXPECT_NEAR(xs.back(), 0.05, 1e-9);
}

bl::LqrTable<double, 4> two_length_table()
{
    bl::LqrTable<double, 4> t{};
    t.count = 2;
    t.length[0] = 0.1;
    t.length[1] = 0.3;
    for (int i = 0; i < 2; ++i) {
        t.a[i].setIdentity();
        t.b[i] << 0.0, 0.001 * (i + 1), 0.0, -0.002 * (i + 1);
        t.k[i] << 1000.0 * (i + 1), 100.0, -200.0, 10.0;
        t.l[i].setZero();
        t.l[i](0, 0) = 0.5;
        t.l[i](2, 1) = 0.25 * (i + 1);
    }
    return t;
}

TEST(LqrTravel, VoltageIsFeedforwardPlusGainTimesErrorInterpolatedInTheRope)
{
    bl::LqrTravel<double, 4> lqr{};
    bl::TravelConstants<double> c{};
    c.phi = 10.0;
    c.gamma = 2.0;
    c.lambda = 3.0;
    c.alpha1 = 0.5;
    c.alpha2 = 0.25;
    c.u_max = 24.0;
    c.ts = kTs;
    ASSERT_TRUE(lqr.configure(two_length_table(), c));
    lqr.reset(1.0);
    // halfway between the lengths: K = [1500, 100, -200, 10], L(2,1) = 0.375
    const auto o = lqr.step(1.001, 0.01, 0.1, 1.0, 0.2, 0.02);
    EXPECT_DOUBLE_EQ(o.friction, 0.5);                       // moving forward (eq 17)
    EXPECT_DOUBLE_EQ(o.u_ff, 10.0 * 0.01 + 2.0 * 0.1 + 3.0 * 0.5);
    EXPECT_NEAR(o.u_fb, 1500.0 * 0.001 + 100.0 * 0.01, 1e-12);  // no swing estimate yet
    EXPECT_DOUBLE_EQ(o.u, o.u_raw);
    // observer: A = I, B (u - lambda f), L on the innovations (0 for x, 0.02 rad for theta)
    const double u_model = o.u - 3.0 * 0.5;
    EXPECT_NEAR(lqr.estimate()(1), 0.0015 * u_model, 1e-15);
    EXPECT_NEAR(lqr.estimate()(2), 0.375 * 0.02, 1e-15);
    EXPECT_NEAR(lqr.estimate()(3), -0.003 * u_model, 1e-15);
}

TEST(LqrTravel, SaturatesAndRefusesABadTable)
{
    bl::LqrTravel<double, 4> lqr{};
    bl::TravelConstants<double> c{};
    c.u_max = 24.0;
    c.ts = kTs;
    auto t = two_length_table();
    ASSERT_TRUE(lqr.configure(t, c));
    lqr.reset(0.0);
    const auto o = lqr.step(1.0, 0.0, 0.0, 0.0, 0.1, 0.0);  // 1 m off: saturates
    EXPECT_EQ(o.u, 24.0);
    EXPECT_GT(o.u_raw, 24.0);
    t.length[1] = t.length[0];
    EXPECT_FALSE(lqr.configure(t, c));
    t.count = 1;
    EXPECT_FALSE(lqr.configure(t, c));
}

}  // namespace

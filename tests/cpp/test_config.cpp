// Configuration rules of docs/algorithm.md "Configuration", one by one.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "crane_servo/config.hpp"
#include "crane_servo/fixed_formats_paper.hpp"
#include "paper_config.hpp"

namespace {

using crane_servo::Config;
using crane_servo::ConfigStatus;
using crane_servo_test::paper_config;

template <typename S>
class ConfigTest : public ::testing::Test {};
TYPED_TEST_SUITE(ConfigTest, crane_servo_test::Scalars);

template <typename S>
struct Rule {
    const char* name;
    std::function<void(Config<S>&)> breaks;
    ConfigStatus expected;
};

template <typename S>
std::vector<Rule<S>> rules()
{
    const S nan = std::numeric_limits<S>::quiet_NaN();
    const S inf = std::numeric_limits<S>::infinity();
    using C = Config<S>;
    using CS = ConfigStatus;
    return {
        {"nan ts", [=](C& c) { c.ts = nan; }, CS::kNonFinite},
        {"inf mass", [=](C& c) { c.mass = inf; }, CS::kNonFinite},
        {"nan hoist gain", [=](C& c) { c.hoist.l_vel = nan; }, CS::kNonFinite},
        {"nan travel speed", [=](C& c) { c.travel.speed_max = nan; }, CS::kNonFinite},
        {"ts zero", [](C& c) { c.ts = S(0); }, CS::kSampleTime},
        {"mass negative", [](C& c) { c.mass = S(-1); }, CS::kMass},
        {"gravity zero", [](C& c) { c.gravity = S(0); }, CS::kGravity},
        {"k_theta negative", [](C& c) { c.k_theta = S(-0.1); }, CS::kSwingGain},
        {"rope_min zero", [](C& c) { c.rope_min = S(0); }, CS::kRopeMin},
        {"rope_max equal", [](C& c) { c.rope_max = c.rope_min; }, CS::kRopeRange},
        {"swing_limit zero", [](C& c) { c.swing_limit = S(0); }, CS::kSwingLimit},
        {"swing_limit above pi/2", [](C& c) { c.swing_limit = S(1.6); }, CS::kSwingLimit},
        {"n_final zero", [](C& c) { c.n_final = 0U; }, CS::kFinalSamples},
        {"n_correction odd", [](C& c) { c.n_correction = 501U; }, CS::kCorrectionSamples},
        {"n_correction zero", [](C& c) { c.n_correction = 0U; }, CS::kCorrectionSamples},
        {"move too long", [](C& c) { c.n_correction = 0x7FFFFFFEU; }, CS::kCorrectionSamples},
        {"passivity", [](C& c) { c.k_theta = S(0.149); }, CS::kPassivity},
        {"travel a one", [](C& c) { c.travel.a = S(1); }, CS::kTravelModelA},
        {"hoist a zero", [](C& c) { c.hoist.a = S(0); }, CS::kHoistModelA},
        {"travel b zero", [](C& c) { c.travel.b = S(0); }, CS::kTravelModelB},
        {"hoist bd negative", [](C& c) { c.hoist.bd = S(-1); }, CS::kHoistModelBd},
        {"travel friction", [](C& c) { c.travel.alpha2 = S(-1e-4); }, CS::kTravelFriction},
        {"hoist u_max", [](C& c) { c.hoist.u_max = S(0); }, CS::kHoistVoltageLimit},
        {"travel accel", [](C& c) { c.travel.accel_max = S(0); }, CS::kTravelAccelLimit},
        {"hoist speed", [](C& c) { c.hoist.speed_max = S(-0.1); }, CS::kHoistSpeedLimit},
        {"travel no feedback", [](C& c) { c.travel.k_pos = S(0); }, CS::kTravelClosedLoop},
        {"hoist unstable K", [](C& c) { c.hoist.k_vel = S(-1000); }, CS::kHoistClosedLoop},
        {"travel no observer", [](C& c) { c.travel.l_pos = S(0); c.travel.l_vel = S(0); },
         CS::kTravelObserver},
        {"hoist observer", [](C& c) { c.hoist.l_pos = S(2.5); }, CS::kHoistObserver},
    };
}

TYPED_TEST(ConfigTest, PaperConfigurationIsValid)
{
    EXPECT_EQ(crane_servo::validate(paper_config<TypeParam>()), ConfigStatus::kOk);
}

TYPED_TEST(ConfigTest, EveryBrokenRuleIsRefusedWithItsOwnStatus)
{
    for (const auto& rule : rules<TypeParam>()) {
        Config<TypeParam> c = paper_config<TypeParam>();
        rule.breaks(c);
        EXPECT_EQ(crane_servo::validate(c), rule.expected) << rule.name;
    }
}

TYPED_TEST(ConfigTest, PassivityIsOnlyEnforcedWhenAsked)
{
    Config<TypeParam> c = paper_config<TypeParam>();
    c.k_theta = TypeParam(0);  // swing control off (Fig. 8)
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kPassivity);
    c.enforce_passivity = false;
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kOk);
}

TYPED_TEST(ConfigTest, SwingLimitOfExactlyHalfPiIsAccepted)
{
    Config<TypeParam> c = paper_config<TypeParam>();
    c.swing_limit = crane_servo::lit<TypeParam>(crane_servo_test::kPi / 2.0);
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kOk);
}

// The default fault limit (config.hpp, kDefaultSwingLimit) is a valid, physical one: about
// 20 deg, where 1/cos theta is 1.065 (the damping term within 7 % of its small-angle value).
TYPED_TEST(ConfigTest, DefaultSwingLimitIsValidAndWellInsideHalfPi)
{
    Config<TypeParam> c = paper_config<TypeParam>();
    c.swing_limit = Config<TypeParam>{}.swing_limit;
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kOk);
    const double limit = static_cast<double>(c.swing_limit);
    EXPECT_NEAR(limit, 0.35, 1e-7);
    EXPECT_LT(1.0 / std::cos(limit), 1.07);
    EXPECT_GT(limit, 4.0 * 5.0 * crane_servo_test::kPi / 180.0);  // 4x a 5 deg swing
}

TEST(ConfigDefaultTest, FixedPointDefaultSwingLimitIsTheSameAngle)
{
    const crane_servo::Config<crane_servo::PaperFixed> q{};
    EXPECT_NEAR(q.swing_limit.to_double(), crane_servo::kDefaultSwingLimit, 1e-9);
}

TEST(ConfigMessageTest, EveryStatusHasItsOwnMessage)
{
    std::set<std::string> seen;
    const int last = static_cast<int>(ConfigStatus::kHoistObserver);
    for (int i = 1; i <= last; ++i) {
        const std::string text = crane_servo::message(static_cast<ConfigStatus>(i));
        EXPECT_FALSE(text.empty()) << i;
        EXPECT_TRUE(seen.insert(text).second) << "duplicate message: " << text;
    }
    EXPECT_STREQ(crane_servo::message(ConfigStatus::kOk), "");
}

// The stability rules of validate() (theorem ii), tested through validate() itself: gains
// are solved in the test so that A - B K (or A - L C) has the requested poles, and the
// eigenvalues of the matrix built here are checked with Eigen's solver, independent of the
// Jury test validate() uses.
template <typename S>
class StabilityRuleTest : public ::testing::Test {
protected:
    using Axis = crane_servo::AxisConfig<S>;

    // Travel gains placing the closed-loop poles at p1, p2: with A = [[1, Ts], [0, a]],
    // B = [0, b]^T, trace(A - B K) = 1 + a - b k_vel and det(A - B K) = a - b k_vel + Ts b k_pos.
    static Config<S> with_loop_poles(double p1, double p2)
    {
        Config<S> c = paper_config<S>();
        const double a = static_cast<double>(c.travel.a);
        const double b = static_cast<double>(c.travel.b);
        const double ts = static_cast<double>(c.ts);
        const double k_vel = (1.0 + a - (p1 + p2)) / b;
        const double k_pos = (p1 * p2 - a + b * k_vel) / (ts * b);
        c.travel.k_vel = static_cast<S>(k_vel);
        c.travel.k_pos = static_cast<S>(k_pos);
        return c;
    }

    // Hoist observer gains placing the poles of A - L C (C = [1, 0]) at p1, p2:
    // trace = 1 - l_pos + a, det = (1 - l_pos) a + Ts l_vel.
    static Config<S> with_observer_poles(double p1, double p2)
    {
        Config<S> c = paper_config<S>();
        const double a = static_cast<double>(c.hoist.a);
        const double ts = static_cast<double>(c.ts);
        const double l_pos = 1.0 + a - (p1 + p2);
        const double l_vel = (p1 * p2 - (1.0 - l_pos) * a) / ts;
        c.hoist.l_pos = static_cast<S>(l_pos);
        c.hoist.l_vel = static_cast<S>(l_vel);
        return c;
    }

    static double spectral_radius(const Eigen::Matrix2d& m)
    {
        return m.eigenvalues().cwiseAbs().maxCoeff();
    }

    static Eigen::Matrix2d loop_matrix(const Config<S>& c)
    {
        Eigen::Matrix2d m;
        m << 1.0, double(c.ts), -double(c.travel.b) * double(c.travel.k_pos),
            double(c.travel.a) - double(c.travel.b) * double(c.travel.k_vel);
        return m;
    }

    static Eigen::Matrix2d observer_matrix(const Config<S>& c)
    {
        Eigen::Matrix2d m;
        m << 1.0 - double(c.hoist.l_pos), double(c.ts), -double(c.hoist.l_vel), double(c.hoist.a);
        return m;
    }
};
TYPED_TEST_SUITE(StabilityRuleTest, crane_servo_test::Scalars);

// Radii 0.99 / 1.01 sit 1 % from the boundary: far outside the scalar's rounding of the
// gains (relative 6e-8 in float), so the expected side is not a matter of rounding.
TYPED_TEST(StabilityRuleTest, ClosedLoopPolesInsideTheUnitCircleAreAccepted)
{
    for (const auto& poles : {std::pair{0.62, 0.88}, std::pair{-0.99, 0.99}, std::pair{0.0, 0.0}}) {
        const auto c = this->with_loop_poles(poles.first, poles.second);
        EXPECT_LT(this->spectral_radius(this->loop_matrix(c)), 1.0);
        EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kOk) << poles.first << " " << poles.second;
    }
}

TYPED_TEST(StabilityRuleTest, ClosedLoopPolesOutsideTheUnitCircleAreRefusedNamingTheAxis)
{
    for (const auto& poles : {std::pair{1.01, 0.5}, std::pair{-1.01, 0.5}, std::pair{0.5, -1.5}}) {
        const auto c = this->with_loop_poles(poles.first, poles.second);
        EXPECT_GT(this->spectral_radius(this->loop_matrix(c)), 1.0);
        EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kTravelClosedLoop)
            << poles.first << " " << poles.second;
    }
    EXPECT_NE(std::string(crane_servo::message(ConfigStatus::kTravelClosedLoop)).find("travel"),
              std::string::npos);
}

TYPED_TEST(StabilityRuleTest, ObserverPolesDecideTheObserverRule)
{
    const auto good = this->with_observer_poles(0.3, 0.35);
    EXPECT_LT(this->spectral_radius(this->observer_matrix(good)), 1.0);
    EXPECT_EQ(crane_servo::validate(good), ConfigStatus::kOk);
    const auto bad = this->with_observer_poles(0.3, 1.01);
    EXPECT_GT(this->spectral_radius(this->observer_matrix(bad)), 1.0);
    EXPECT_EQ(crane_servo::validate(bad), ConfigStatus::kHoistObserver);
}

TYPED_TEST(StabilityRuleTest, PaperGainsPlaceTheRequestedPoles)
{
    // Eigenvalues of A - B K and A - L C of the paper's configuration, by Eigen's solver:
    // travel {0.62, 0.88} (the paper's); hoist observer {0.3, 0.35} (paper_config.hpp). The
    // configuration is rounded to S: measured 8.9e-16 (double) and 5.9e-7 (float, the observer
    // pole: l_vel ~ 50 rounded to float moves det(A - L C) by ~3e-7), bounds ~4x that.
    const auto c = paper_config<TypeParam>();
    const double bound = std::is_same<TypeParam, float>::value ? 2e-6 : 4e-15;
    Eigen::Vector2d loop = this->loop_matrix(c).eigenvalues().real();
    std::sort(loop.data(), loop.data() + 2);
    EXPECT_NEAR(loop(0), 0.62, bound);
    EXPECT_NEAR(loop(1), 0.88, bound);
    Eigen::Vector2d obs = this->observer_matrix(c).eigenvalues().real();
    std::sort(obs.data(), obs.data() + 2);
    EXPECT_NEAR(obs(0), 0.3, bound);
    EXPECT_NEAR(obs(1), 0.35, bound);
}

}  // namespace

// Sample-exact LSPB planner and generator (docs/algorithm.md "A move", Table III).
#include <cmath>
#include <cstdint>
#include <limits>

#include <gtest/gtest.h>

#include "crane_servo/lspb.hpp"
#include "crane_servo/scalar_traits.hpp"
#include "paper_config.hpp"

namespace {

using crane_servo::Lspb;

template <typename S>
class LspbTest : public ::testing::Test {
protected:
    // Forward-Euler double integration of the profile, as the reference model does (eq 14).
    struct End {
        double position;
        double velocity;
    };
    static End integrate(const Lspb<S>& p, std::uint32_t samples)
    {
        const S ts = S(crane_servo_test::kTs);
        S pos = S(0);
        S vel = S(0);
        for (std::uint32_t j = 0; j < samples; ++j) {
            pos = pos + ts * vel;
            vel = vel + ts * p.acceleration(j);
        }
        return {double(pos), double(vel)};
    }
    static bool plan(Lspb<S>& p, double distance, double accel_max, double speed_max,
                     std::uint32_t max_samples = 900U)
    {
        return p.plan(S(distance), S(accel_max), S(speed_max), S(crane_servo_test::kTs),
                      max_samples);
    }
};
TYPED_TEST_SUITE(LspbTest, crane_servo_test::Scalars);

TYPED_TEST(LspbTest, TravelOfTableIIIGivesBlend400Cruise100)
{
    Lspb<TypeParam> p;
    ASSERT_TRUE(this->plan(p, 0.50 - 0.05, 0.0225, 0.09));
    EXPECT_EQ(p.blend_samples(), 400U);
    EXPECT_EQ(p.cruise_samples(), 100U);
    EXPECT_EQ(p.duration(), 900U);
    EXPECT_NEAR(double(p.accel()), 0.0225, 1e-6);
}

TYPED_TEST(LspbTest, HoistOfTableIIIGivesBlend200Cruise0)
{
    Lspb<TypeParam> p;
    ASSERT_TRUE(this->plan(p, 0.05 - 0.25, 0.05, 0.1));
    EXPECT_EQ(p.blend_samples(), 200U);
    EXPECT_EQ(p.cruise_samples(), 0U);
    EXPECT_NEAR(double(p.accel()), -0.05, 1e-6);
}

TYPED_TEST(LspbTest, EulerIntegrationLandsOnTheTargetWithZeroVelocity)
{
    const double tol = crane_servo_test::tolerance<TypeParam>();
    for (const double distance : {0.45, -0.45, -0.2, 0.2, 0.013, -0.3333, 1e-4}) {
        Lspb<TypeParam> p;
        ASSERT_TRUE(this->plan(p, distance, 0.0225, 0.09, 5000U)) << distance;
        const auto end = this->integrate(p, p.duration() + 50U);
        EXPECT_NEAR(end.position, distance, tol) << distance;
        EXPECT_NEAR(end.velocity, 0.0, tol) << distance;
    }
}

TYPED_TEST(LspbTest, AccelerationAndSpeedStayWithinTheLimits)
{
    for (double distance = 0.001; distance < 1.0; distance += 0.0371) {
        Lspb<TypeParam> p;
        ASSERT_TRUE(this->plan(p, distance, 0.0225, 0.09, 5000U));
        EXPECT_LE(double(p.accel()), 0.0225 * (1.0 + 1e-5)) << distance;
        const double peak = double(p.accel()) * p.blend_samples() * crane_servo_test::kTs;
        EXPECT_LE(peak, 0.09 * (1.0 + 1e-5)) << distance;
    }
}

TYPED_TEST(LspbTest, ProfileIsPlusAThenCruiseThenMinusA)
{
    Lspb<TypeParam> p;
    ASSERT_TRUE(this->plan(p, 0.45, 0.0225, 0.09));
    const TypeParam a = p.accel();
    EXPECT_EQ(p.acceleration(0), a);
    EXPECT_EQ(p.acceleration(399), a);
    EXPECT_EQ(p.acceleration(400), TypeParam(0));
    EXPECT_EQ(p.acceleration(499), TypeParam(0));
    EXPECT_EQ(p.acceleration(500), -a);
    EXPECT_EQ(p.acceleration(899), -a);
    EXPECT_EQ(p.acceleration(900), TypeParam(0));
}

TYPED_TEST(LspbTest, ShiftedProfileStartsLate)
{
    Lspb<TypeParam> p;
    ASSERT_TRUE(this->plan(p, -0.2, 0.05, 0.1));
    p.set_start(500U);
    EXPECT_EQ(p.acceleration(499), TypeParam(0));
    EXPECT_EQ(p.acceleration(500), p.accel());
    EXPECT_EQ(p.acceleration(899), -p.accel());
    EXPECT_EQ(p.acceleration(900), TypeParam(0));
}

TYPED_TEST(LspbTest, ZeroDistanceGivesZeroAcceleration)
{
    Lspb<TypeParam> p;
    ASSERT_TRUE(this->plan(p, 0.0, 0.0225, 0.09));
    EXPECT_EQ(p.accel(), TypeParam(0));
    EXPECT_EQ(p.blend_samples(), 1U);
    EXPECT_EQ(p.acceleration(0), TypeParam(0));
}

TYPED_TEST(LspbTest, ProfileLongerThanTheLimitIsRefusedAndLeavesThePlanUnchanged)
{
    Lspb<TypeParam> p;
    ASSERT_TRUE(this->plan(p, 0.45, 0.0225, 0.09));
    EXPECT_FALSE(this->plan(p, 0.46, 0.0225, 0.09));  // 901 samples
    EXPECT_FALSE(this->plan(p, 1e30, 0.0225, 0.09));  // saturated sample counts
    EXPECT_EQ(p.duration(), 900U);
    EXPECT_EQ(p.cruise_samples(), 100U);
}

TEST(ScalarTraitsTest, CeilToleranceKeepsExactRatiosInteger)
{
    using TD = crane_servo::ScalarTraits<double>;
    using TF = crane_servo::ScalarTraits<float>;
    EXPECT_EQ(TD::ceil_count(0.09 / (0.0225 * 0.01)), 400U);
    EXPECT_EQ(TF::ceil_count(0.09F / (0.0225F * 0.01F)), 400U);
    EXPECT_EQ(TD::ceil_count(400.001), 401U);
    EXPECT_EQ(TD::ceil_count(0.0), 0U);
    EXPECT_EQ(TD::ceil_count(-3.0), 0U);
    EXPECT_EQ(TD::ceil_count(1e300), TD::kMaxCount);
    EXPECT_EQ(TF::ceil_count(std::numeric_limits<float>::quiet_NaN()), 0U);
}

}  // namespace

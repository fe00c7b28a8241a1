// The enhanced mode (docs/enhanced_mode.md): its configuration rules, the shaped plan's
// landing, offset-free tracking of an unknown constant load, the swing observer against the
// backward difference of a quantised angle, step 0 against the paper's checks.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <gtest/gtest.h>

#include "crane_servo/enhanced.hpp"
#include "crane_servo/fixed_formats_paper.hpp"
#include "crane_servo/servo_controller.hpp"
#include "paper_config.hpp"

namespace {

using crane_servo::Axes;
using crane_servo::ComputedDisturbance;
using crane_servo::Config;
using crane_servo::ConfigStatus;
using crane_servo::ControllerMode;
using crane_servo::CorrectionMode;
using crane_servo::HoistZone;
using crane_servo::kHoist;
using crane_servo::kTravel;
using crane_servo::ServoController;
using crane_servo::Status;

// enhance(design()) of the Python design (crane_servo.design.enhanced), Table I.
template <typename S>
Config<S> enhanced_config()
{
    Config<S> c = crane_servo_test::paper_config<S>();
    c.correction = CorrectionMode::kSmooth;
    c.mode = ControllerMode::kEnhanced;
    auto& e = c.enhanced;
    e.obs_theta = S(0.08249841686800902);
    e.obs_omega = S(0.3551048579184669);
    e.k_angle = S(2.6313839697227475);
    e.k_rate = S(0.4853243617515404);
    e.k_excursion = S(6.0978732818777495);
    e.k_excursion_rate = S(3.932819717120466);
    e.travel_l_pos = S(0.8778694065484961);
    e.travel_l_vel = S(23.09974067673762);
    e.travel_l_dist = S(-0.37097485006989395);
    e.hoist_l_pos = S(0.9935702170113133);
    e.hoist_l_vel = S(21.2498655209015);
    e.hoist_l_dist = S(-0.9130339704086078);
    e.dist_max = S(0.05);
    return c;
}

template <typename S>
class EnhancedTest : public ::testing::Test {};
TYPED_TEST_SUITE(EnhancedTest, crane_servo_test::Scalars);

TYPED_TEST(EnhancedTest, ConfigurationRulesRefuseWhatTheModeCannotRun)
{
    using S = TypeParam;
    EXPECT_EQ(crane_servo::validate(enhanced_config<S>()), ConfigStatus::kOk);

    Config<S> c = enhanced_config<S>();
    c.correction = CorrectionMode::kPaper;  // its velocity jumps are not a plan to return to
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kEnhancedMode);
    c = enhanced_config<S>();
    c.mode = static_cast<ControllerMode>(7);
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kEnhancedMode);
    c = enhanced_config<S>();
    c.enhanced.dist_max = S(0);
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kEnhancedGains);
    c = enhanced_config<S>();
    c.enhanced.hoist_l_dist = S(1e3);  // disturbance row far too strong: observer unstable
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kEnhancedGains);
    c = enhanced_config<S>();
    c.enhanced.k_angle = std::numeric_limits<S>::quiet_NaN();
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kNonFinite);
    EXPECT_STREQ(crane_servo::nonfinite_message(c), "enhanced.k_angle must be finite");

    // The paper's mode ignores the enhanced block, even a broken one.
    c.mode = ControllerMode::kPaper;
    EXPECT_EQ(crane_servo::validate(c), ConfigStatus::kOk);
}

TEST(EnhancedFixed, FixedPointRefusesTheEnhancedMode)
{
    Config<crane_servo::PaperFixed> q{};
    ASSERT_EQ(crane_servo::convert_config(enhanced_config<double>(), q), nullptr);
    EXPECT_EQ(crane_servo::validate(q), ConfigStatus::kEnhancedMode);
}

// Trip 1 on the controller's own linear model with ideal sensors and no swing, the plant's
// disturbance being the load's forces as the controller computes them plus `extra` (a load
// it does not know).
template <typename S>
struct Trip {
    Axes<S> final_error{Axes<S>::Zero()};
    S max_travel_accel{0};
    S first_travel_accel{0};
    bool landed_exactly{false};
};

template <typename S>
Trip<S> run_trip(const Config<S>& config, const Axes<S>& extra)
{
    ServoController<S> ctl;
    EXPECT_EQ(ctl.configure(config), ConfigStatus::kOk);
    EXPECT_EQ(ctl.reset(S(0.05), S(0.25)), Status::kOk);
    EXPECT_EQ(ctl.start_move(S(0.50), S(0.05), HoistZone::kAccelerating), Status::kOk);
    ComputedDisturbance<S> model;
    // The load's forces as the controller models them; no Coulomb friction (the plant's
    // would be signed by its own velocity, which this model does not have).
    model.configure({Axes<S>(config.travel.c, config.hoist.c), Axes<S>(Axes<S>::Zero()),
                     Axes<S>(Axes<S>::Zero()), config.mass, config.gravity});
    crane_servo_test::LinearPlant<S> plant(config, S(0.05), S(0.25));
    Trip<S> out;
    Axes<S> u;
    for (int k = 0; k < 1400; ++k) {
        EXPECT_EQ(ctl.step(plant.state.position(kTravel), plant.state.position(kHoist), S(0), u),
                  Status::kOk);
        const auto& s = ctl.signals();
        if (k == 0) out.first_travel_accel = s.a_r(kTravel);
        out.max_travel_accel = std::max(out.max_travel_accel, S(std::abs(s.a_r(kTravel))));
        const Axes<S> v_ref = s.reference.velocity + config.ts * s.u_c;
        const Axes<S> fd =
            model.update(s.u_c, {plant.state.position(kHoist), S(0), S(1), S(0)}, v_ref);
        plant.update(u, fd + extra);
    }
    out.final_error = plant.state.position - Axes<S>(S(0.50), S(0.05));
    out.landed_exactly = ctl.reference().position(kTravel) == S(0.50) &&
                         ctl.reference().velocity(kTravel) == S(0);
    return out;
}

TYPED_TEST(EnhancedTest, OffsetFreeUnderAnUnknownConstantLoad)
{
    using S = TypeParam;
    // 0.8 kg more than the model on the hoist (c m g), a friction-sized push on the travel.
    // Friction-free model and plant: the load is the only thing the model misses.
    const Axes<S> extra(S(2e-3), S(13e-3 * 13.5e-3 * 0.8 * 9.81));
    const auto frictionless = [](Config<S> c) {
        c.travel.alpha1 = c.travel.alpha2 = c.hoist.alpha1 = c.hoist.alpha2 = S(0);
        return c;
    };
    const Trip<S> enhanced = run_trip(frictionless(enhanced_config<S>()), extra);
    Config<S> paper = crane_servo_test::paper_config<S>();
    paper.correction = CorrectionMode::kSmooth;
    const Trip<S> plain = run_trip(frictionless(paper), extra);
    // One encoder count: 0.058 mm (x), 0.021 mm (l). The paper's law ends 1.2 mm and 0.41 mm
    // off (no integral action); the disturbance states remove the offset (measured 3e-6 m
    // travel, 1e-12 m hoist in double; 3e-6 m and 1.3e-7 m in float).
    const double counts[2] = {5.75e-5, 2.07e-5};
    for (int i = 0; i < 2; ++i) {
        EXPECT_LT(std::abs(double(enhanced.final_error(i))), 0.1 * counts[i]) << i;
    }
    for (int i = 0; i < 2; ++i) EXPECT_GT(std::abs(double(plain.final_error(i))), 5 * counts[i]);
}

TYPED_TEST(EnhancedTest, ShapedPlanStartsSoftAndLandsExactly)
{
    using S = TypeParam;
    const Trip<S> t = run_trip(enhanced_config<S>(), Axes<S>(Axes<S>::Zero()));
    // A quarter of the first step waits half a pendulum period (docs); the catch-up of that
    // lag stays within 30 % of the LSPB's 0.0225 m/s^2 (measured 0.0260).
    EXPECT_NEAR(double(t.first_travel_accel), 0.75 * 0.0225, 1e-6);
    EXPECT_LT(double(t.max_travel_accel), 1.3 * 0.0225);
    EXPECT_TRUE(t.landed_exactly);
}

// Step 0 of the enhanced law takes a short path when every measurement is in range: the
// outcome (status, fault bits) must be the paper's check, value for value, at the limits
// (inclusive for the rope and |x|, exclusive for |theta|) and for NaN and infinities.
TYPED_TEST(EnhancedTest, MeasurementChecksAreThePapers)
{
    using S = TypeParam;
    const Config<S> enhanced = enhanced_config<S>();
    Config<S> paper = crane_servo_test::paper_config<S>();
    paper.correction = CorrectionMode::kSmooth;
    const S inf = std::numeric_limits<S>::infinity();
    const S nan = std::numeric_limits<S>::quiet_NaN();
    const S l_min = enhanced.rope_min;
    const S l_max = enhanced.rope_max;
    const S lim = enhanced.swing_limit;
    const S x_lim = S(crane_servo::kTravelLimit);
    const S l0 = S(0.5) * (l_min + l_max);
    struct Case {
        S x, l, theta;
        bool ok;
    };
    const Case cases[] = {
        {S(0.1), l0, S(0.01), true},
        {S(0.1), l_min, S(0), true},
        {S(0.1), l_max, S(0), true},
        {x_lim, l0, S(0), true},
        {-x_lim, l0, S(0), true},
        {S(0.1), l0, std::nextafter(lim, S(0)), true},
        {S(0.1), l0, -std::nextafter(lim, S(0)), true},
        {S(0.1), std::nextafter(l_min, S(0)), S(0), false},
        {S(0.1), std::nextafter(l_max, inf), S(0), false},
        {S(0.1), S(0), S(0), false},
        {S(0.1), -l0, S(0), false},
        {S(0.1), l0, lim, false},
        {S(0.1), l0, -lim, false},
        {std::nextafter(x_lim, inf), l0, S(0), false},
        {-std::nextafter(x_lim, inf), l0, S(0), false},
        {nan, l0, S(0), false},
        {S(0.1), nan, S(0), false},
        {S(0.1), l0, nan, false},
        {inf, l0, S(0), false},
        {S(0.1), inf, S(0), false},
        {S(0.1), -inf, S(0), false},
        {S(0.1), l0, inf, false},
        {nan, inf, lim, false},
        {-inf, S(0), nan, false},
    };
    int index = 0;
    for (const Case& c : cases) {
        std::uint32_t faults[2] = {0U, 0U};
        Status status[2] = {Status::kOk, Status::kOk};
        const Config<S>* configs[2] = {&paper, &enhanced};
        for (int m = 0; m < 2; ++m) {
            ServoController<S> ctl;
            ASSERT_EQ(ctl.configure(*configs[m]), ConfigStatus::kOk);
            ASSERT_EQ(ctl.reset(S(0.05), l0), Status::kOk);
            Axes<S> u;
            status[m] = ctl.step(c.x, c.l, c.theta, u);
            faults[m] = ctl.signals().faults;
        }
        EXPECT_EQ(status[0], c.ok ? Status::kOk : Status::kFault) << index;
        EXPECT_EQ(status[1], status[0]) << index;
        EXPECT_EQ(faults[1], faults[0]) << index;
        EXPECT_EQ(faults[0] == 0U, c.ok) << index;
        ++index;
    }
}

TEST(SwingObserver, BeatsTheBackwardDifferenceOfAQuantisedAngle)
{
    // A free linear pendulum, l = 0.25 m, amplitude 5 mrad (3 counts of 1.53 mrad), 10 s.
    const double g = 9.81;
    const double l = 0.25;
    const double ts = 0.01;
    const double w = std::sqrt(g / l);
    const double q = 2.0 * crane_servo_test::kPi / 4096.0;
    crane_servo::SwingObserver<double> obs;
    obs.configure(0.08249841686800902, 0.3551048579184669, g, ts);
    obs.reset();
    double err_obs = 0.0;
    double err_bd = 0.0;
    double previous = 0.0;
    int n = 0;
    for (int k = 0; k < 1000; ++k) {
        const double t = k * ts;
        const double y = q * std::round(5e-3 * std::cos(w * t) / q);
        const double rate = -5e-3 * w * std::sin(w * t);
        obs.update(y, l, 0.0);
        obs.set_command(0.0);
        if (k >= 200) {  // after the observer's transient (2 s)
            err_obs += (obs.omega() - rate) * (obs.omega() - rate);
            err_bd += ((y - previous) / ts - rate) * ((y - previous) / ts - rate);
            ++n;
        }
        previous = y;
    }
    // rms: the backward difference ~0.045 rad/s (counts over one sample), the observer
    // ~0.005; at least 4x better.
    EXPECT_LT(std::sqrt(err_obs / n), 0.25 * std::sqrt(err_bd / n));
}

}  // namespace

// The parts of Fig. 2 on their own: reference model, observer, computed disturbance,
// feedforward, state feedback, swing damping.
#include <cmath>

#include <gtest/gtest.h>

#include "crane_servo/disturbance.hpp"
#include "crane_servo/feedforward.hpp"
#include "crane_servo/observer.hpp"
#include "crane_servo/reference_model.hpp"
#include "crane_servo/state_feedback.hpp"
#include "crane_servo/swing_damping.hpp"
#include "paper_config.hpp"

namespace {

using crane_servo::Axes;
using crane_servo::AxesState;
using crane_servo::kHoist;
using crane_servo::kTravel;

template <typename S>
Axes<S> pair(double x, double l)
{
    return Axes<S>(S(x), S(l));
}

template <typename S>
struct Model {
    crane_servo::Config<S> c = crane_servo_test::paper_config<S>();
    Axes<S> a{c.travel.a, c.hoist.a};
    Axes<S> b{c.travel.b, c.hoist.b};
    Axes<S> bd{c.travel.bd, c.hoist.bd};
};

template <typename S>
class ComponentTest : public ::testing::Test {};
TYPED_TEST_SUITE(ComponentTest, crane_servo_test::Scalars);

TYPED_TEST(ComponentTest, ReferenceModelIntegratesForwardEuler)
{
    using S = TypeParam;
    crane_servo::ReferenceModel<S> rm;
    rm.configure(S(0.01));
    rm.reset(pair<S>(0.05, 0.25));
    rm.update(pair<S>(2.0, -1.0));
    // Position uses the velocity at the start of the sample (eq 15).
    EXPECT_EQ(rm.state().position(kTravel), S(0.05));
    EXPECT_NEAR(double(rm.state().velocity(kTravel)), 0.02, 1e-7);
    rm.update(pair<S>(0.0, 0.0));
    EXPECT_NEAR(double(rm.state().position(kTravel)), 0.05 + 0.0002, 1e-7);
    EXPECT_NEAR(double(rm.state().position(kHoist)), 0.25 - 0.0001, 1e-7);
}

TYPED_TEST(ComponentTest, ObserverConvergesToConstantPosition)
{
    using S = TypeParam;
    const Model<S> m;
    crane_servo::Observer<S> obs;
    obs.configure({m.a, m.b, m.bd, pair<S>(m.c.travel.l_pos, m.c.hoist.l_pos),
                   pair<S>(m.c.travel.l_vel, m.c.hoist.l_vel)},
                  m.c.ts);
    obs.reset(pair<S>(0.0, 0.3));
    const Axes<S> y = pair<S>(0.2, 0.1);
    for (int k = 0; k < 200; ++k) obs.update(y, Axes<S>::Zero(), Axes<S>::Zero());
    EXPECT_NEAR(double(obs.state().position(kTravel)), 0.2, 1e-5);
    EXPECT_NEAR(double(obs.state().position(kHoist)), 0.1, 1e-5);
    EXPECT_NEAR(double(obs.state().velocity(kTravel)), 0.0, 1e-4);
}

TYPED_TEST(ComponentTest, ObserverFollowsThePlantExactlyFromTheSameState)
{
    using S = TypeParam;
    const Model<S> m;
    crane_servo::Observer<S> obs;
    obs.configure({m.a, m.b, m.bd, pair<S>(0.9, 0.9), pair<S>(5.0, 5.0)}, m.c.ts);
    obs.reset(pair<S>(0.1, 0.2));
    crane_servo_test::LinearPlant<S> plant(m.c, S(0.1), S(0.2));
    for (int k = 0; k < 300; ++k) {
        const Axes<S> u = pair<S>(3.0 * std::sin(0.05 * k), -2.0);
        const Axes<S> fd = pair<S>(0.001, -0.004);
        obs.update(plant.state.position, u, fd);
        plant.update(u, fd);
    }
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(double(obs.state().position(i)), double(plant.state.position(i)), 1e-5);
        EXPECT_NEAR(double(obs.state().velocity(i)), double(plant.state.velocity(i)), 1e-5);
    }
}

TYPED_TEST(ComponentTest, FeedforwardMakesTheModelVelocityFollowTheReference)
{
    using S = TypeParam;
    const Model<S> m;
    crane_servo::Feedforward<S> ff;
    ff.configure(m.a, m.b, m.bd, m.c.ts);
    const Axes<S> v_rm = pair<S>(0.05, -0.03);
    const Axes<S> u_c = pair<S>(0.0225, 0.05);
    const Axes<S> fd = pair<S>(0.002, -0.04);
    const Axes<S> u = ff.update(v_rm, u_c, fd);
    // eq 18 with the model's sign: a v + b u_ff - bd f_d = v + Ts u_c.
    const Axes<S> v_next = m.a * v_rm + m.b * u - m.bd * fd;
    const Axes<S> v_ref = v_rm + m.c.ts * u_c;
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(double(v_next(i)), double(v_ref(i)), 1e-6);
    }
}

TYPED_TEST(ComponentTest, StateFeedbackZeroErrorGivesZeroOutput)
{
    using S = TypeParam;
    crane_servo::StateFeedback<S> fb;
    fb.configure(pair<S>(400.0, 50.0), pair<S>(30.0, 10.0));
    AxesState<S> r;
    r.position = pair<S>(0.3, 0.2);
    r.velocity = pair<S>(0.01, -0.02);
    EXPECT_TRUE((fb.update(r, r) == Axes<S>::Zero()).all());

    AxesState<S> e = r;
    e.position(kTravel) -= S(0.001);
    e.velocity(kHoist) += S(0.01);
    const Axes<S> u = fb.update(r, e);
    EXPECT_NEAR(double(u(kTravel)), 0.4, 1e-4);
    EXPECT_NEAR(double(u(kHoist)), -0.1, 1e-4);
}

template <typename S>
crane_servo::ComputedDisturbance<S> paper_disturbance()
{
    const auto c = crane_servo_test::paper_config<S>();
    crane_servo::ComputedDisturbance<S> d;
    d.configure({pair<S>(double(c.travel.c), double(c.hoist.c)),
                 pair<S>(double(c.travel.alpha1), double(c.hoist.alpha1)),
                 pair<S>(double(c.travel.alpha2), double(c.hoist.alpha2)), c.mass, c.gravity});
    return d;
}

TYPED_TEST(ComponentTest, HangingLoadAtRestLoadsOnlyTheHoist)
{
    using S = TypeParam;
    const auto d = paper_disturbance<S>();
    const Axes<S> fd = d.update(Axes<S>::Zero(), {S(0.3), S(0), S(1), S(0)}, Axes<S>::Zero());
    EXPECT_EQ(fd(kTravel), S(0));
    // f_dl = -c_l m g: the load's weight pulls the rope out.
    EXPECT_NEAR(double(fd(kHoist)), -13e-3 * 13.5e-3 * 0.8 * 9.81, 1e-7);
}

TYPED_TEST(ComponentTest, DisturbanceMatchesEquations4And5)
{
    using S = TypeParam;
    const auto d = paper_disturbance<S>();
    const double th = 0.1, rate = -0.3, l = 0.4, ux = 0.02, ul = -0.05;
    const Axes<S> fd = d.update(pair<S>(ux, ul),
                                {S(l), S(std::sin(th)), S(std::cos(th)), S(rate)},
                                Axes<S>::Zero());
    const double s = std::sin(th), c = std::cos(th), m = 0.8, g = 9.81;
    const double fx = 13e-3 * 37.5e-3 * m * (s * s * ux + s * ul - l * s * rate * rate - g * c * s);
    const double fl = 13e-3 * 13.5e-3 * m * (ul + s * ux - l * rate * rate - g * c);
    EXPECT_NEAR(double(fd(kTravel)), fx, 1e-8);
    EXPECT_NEAR(double(fd(kHoist)), fl, 1e-8);
}

TYPED_TEST(ComponentTest, CoulombFrictionFollowsTheReferenceVelocitySign)
{
    using S = TypeParam;
    const auto d = paper_disturbance<S>();
    EXPECT_EQ(d.coulomb(S(0.01), kTravel), S(23e-4));
    EXPECT_EQ(d.coulomb(S(-2e-6), kTravel), S(-21e-4));
    EXPECT_EQ(d.coulomb(S(0), kTravel), S(0));
    // Rounding residue of an Euler-integrated profile is rest, not motion.
    EXPECT_EQ(d.coulomb(S(1e-17), kHoist), S(0));
    EXPECT_EQ(d.coulomb(S(-9e-7), kTravel), S(0));
    EXPECT_EQ(d.coulomb(S(0.01), kHoist), S(13e-4));
    EXPECT_EQ(d.coulomb(S(-0.01), kHoist), S(-14e-4));
}

TYPED_TEST(ComponentTest, SwingRateIsZeroUntilAnAngleIsKnownThenBackwardDifference)
{
    using S = TypeParam;
    crane_servo::SwingDamping<S> sd;
    sd.configure(S(0.2), S(0.01));
    sd.reset();
    EXPECT_EQ(sd.rate(S(0.05)), S(0));
    sd.update(S(0.05));
    EXPECT_NEAR(double(sd.rate(S(0.06))), 1.0, 1e-4);
    sd.reset();
    EXPECT_EQ(sd.rate(S(0.06)), S(0));
}

TYPED_TEST(ComponentTest, SwingDampingAddsKThetaRateOverCos)
{
    using S = TypeParam;
    crane_servo::SwingDamping<S> sd;
    sd.configure(S(0.2), S(0.01));
    EXPECT_NEAR(double(sd.command(S(0.0225), S(0.5), S(std::cos(0.2)))),
                0.0225 + 0.2 * 0.5 / std::cos(0.2), 1e-6);
}

}  // namespace

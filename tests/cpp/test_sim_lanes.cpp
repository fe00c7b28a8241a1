// The batch plant's lanes (src/sim/batch_plant.hpp, Plant::step_lanes): a plant stepped beside
// others gives the very bits it gives alone, whatever its neighbours' friction model, substep
// count or fate. The single step itself is held to the Python plant by
// tests/python/test_batch_plant.py; this file runs under ASan/UBSan too (the _asan twin).
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <random>

#include "../../src/sim/batch_plant.hpp"

namespace {

using crane_servo_sim::kLanes;
using crane_servo_sim::Plant;

// The paper crane's plant struct (what crane_servo.experiments.batch.plant_struct_values gives for
// Table I at Ts = 10 ms), stick-slip friction.
cs_sim_plant paper_plant()
{
    cs_sim_plant p{};
    p.g = 9.81;
    p.jx = 0.0075;
    p.jl_eff = 0.0067404;
    p.kx = 0.0014;
    p.kl = 0.0014;
    p.bx = 0.0963;
    p.bl = 0.2455;
    p.mcx = 0.00039;
    p.mcl = 0.0001404;
    p.u_max = 24.0;
    p.saturate = 1;
    p.friction = 1;
    p.n_sub = 5;
    const double kinetic[4] = {0.0023, 0.0021, 0.0013, 0.0014};
    for (int i = 0; i < 4; ++i) {
        p.kinetic[i] = kinetic[i];
        p.levels[i] = kinetic[i];
    }
    p.inertia[0] = 0.0075;
    p.inertia[1] = 0.0066;
    p.v_stick = 1e-6;
    return p;
}

// One plant of each kind the kernel steps: stick-slip (kinetic = static, and static 1.5x
// kinetic), tanh friction with its 52 substeps, none, and a locked hoist.
std::array<cs_sim_plant, 5> kinds()
{
    std::array<cs_sim_plant, 5> k{};
    k.fill(paper_plant());
    for (double& level : k[1].levels) level *= 1.5;
    k[2].friction = 2;
    k[2].n_sub = 52;
    k[2].inv_eps = 5000.0;
    k[3].friction = 0;
    k[4].lock_hoist = 1;
    return k;
}

struct Case {
    double y[6];
    double ux, ul;
};

Case random_case(std::mt19937_64& rng, const cs_sim_plant& p)
{
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double speeds[4] = {0.0, 1e-7, 2e-3, -5e-3};
    Case c{};
    c.y[0] = 0.5 * unit(rng);
    c.y[1] = speeds[rng() % 4];
    c.y[2] = 0.05 + 0.45 * unit(rng);
    c.y[3] = p.lock_hoist ? 0.0 : speeds[rng() % 4];
    c.y[4] = 0.1 * unit(rng) - 0.05;
    c.y[5] = 0.4 * unit(rng) - 0.2;
    // near the breakaway forces (stick-slip events inside the sample) or anywhere to +-24 V
    c.ux = rng() % 2 ? 0.3 * (unit(rng) - 0.5) * 10.0 : 48.0 * (unit(rng) - 0.5);
    c.ul = p.mcl * p.g / p.kl + (rng() % 2 ? 0.02 * (unit(rng) - 0.5) : 10.0 * (unit(rng) - 0.5));
    return c;
}

TEST(SimLanes, EachLaneEqualsItsPlantAlone)
{
    const auto plants = kinds();
    std::mt19937_64 rng(11);
    int compared = 0;
    for (int round = 0; round < 300; ++round) {
        const int count = 1 + round % kLanes;
        Plant lanes[kLanes];
        const Plant* ptr[kLanes];
        Case cases[kLanes];
        double y[kLanes][6], alone[kLanes][6], ux[kLanes], ul[kLanes];
        double* ys[kLanes];
        bool ok[kLanes], ok_alone[kLanes];
        for (int l = 0; l < count; ++l) {
            const cs_sim_plant& p = plants[(round + 3 * l) % plants.size()];
            lanes[l] = Plant(p);
            ptr[l] = &lanes[l];
            cases[l] = random_case(rng, p);
            std::memcpy(y[l], cases[l].y, sizeof y[l]);
            std::memcpy(alone[l], cases[l].y, sizeof alone[l]);
            ys[l] = y[l];
            ux[l] = cases[l].ux;
            ul[l] = cases[l].ul;
            ok_alone[l] = Plant(p).step(alone[l], ux[l], ul[l], 0.01);
        }
        Plant::step_lanes(count, ptr, ys, ux, ul, 0.01, ok);
        for (int l = 0; l < count; ++l) {
            ASSERT_EQ(ok[l], ok_alone[l]) << "round " << round << " lane " << l;
            ASSERT_EQ(std::memcmp(y[l], alone[l], sizeof y[l]), 0)
                << "round " << round << " lane " << l;
            ++compared;
        }
    }
    EXPECT_EQ(compared, 300 / kLanes * (kLanes * (kLanes + 1) / 2));
}

TEST(SimLanes, APlantErrorStaysInItsLane)
{
    const auto plants = kinds();
    Plant lanes[3] = {Plant(plants[0]), Plant(plants[3]), Plant(plants[2])};
    const Plant* ptr[3] = {&lanes[0], &lanes[1], &lanes[2]};
    // lane 1 (frictionless) hoists its 2 mm of rope out within the sample: a PlantError
    double y[3][6] = {{0.1, 0.0, 0.3, 0.0, 0.01, 0.0},
                      {0.1, 0.0, 0.002, -0.5, 0.0, 0.0},
                      {0.2, 1e-3, 0.25, 0.0, -0.02, 0.1}};
    double alone[3][6];
    std::memcpy(alone, y, sizeof y);
    double* ys[3] = {y[0], y[1], y[2]};
    const double ux[3] = {3.0, 0.0, -24.0}, ul[3] = {0.5, -24.0, 2.0};
    bool ok[3];
    Plant::step_lanes(3, ptr, ys, ux, ul, 0.01, ok);
    EXPECT_TRUE(ok[0]);
    EXPECT_FALSE(ok[1]);
    EXPECT_TRUE(ok[2]);
    for (int l = 0; l < 3; ++l) {
        EXPECT_EQ(Plant(plants[l == 0 ? 0 : l == 1 ? 3 : 2]).step(alone[l], ux[l], ul[l], 0.01),
                  ok[l]);
        EXPECT_EQ(std::memcmp(y[l], alone[l], sizeof y[l]), 0) << "lane " << l;
    }
}

}  // namespace

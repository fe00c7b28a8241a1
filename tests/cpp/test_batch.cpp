// cs_step_batch_* (src/crane_servo_c_batch.cpp): a batch step equals N single steps bit for
// bit, statuses per element, NULL handling.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "crane_servo/crane_servo.h"
#include "paper_design.hpp"

namespace {

constexpr size_t kN = 6;

// Caller-owned, aligned storage for one controller.
struct Slot {
    alignas(64) unsigned char bytes[1 << 14];
};

cs_controller_d* make(Slot& slot, double k_theta)
{
    cs_config_d c = crane_servo_test::paper_config_as<cs_config_d>(0.5);
    c.k_theta = k_theta;
    c.enforce_passivity = k_theta > 0 ? 1 : 0;
    cs_controller_d* h = nullptr;
    EXPECT_GE(sizeof(slot.bytes), cs_storage_size_d());
    EXPECT_EQ(cs_init_d(slot.bytes, sizeof(slot.bytes), &c, &h), CS_OK) << cs_last_error();
    EXPECT_EQ(cs_reset_d(h, 0.05, 0.25), CS_OK);
    EXPECT_EQ(cs_start_move_d(h, 0.45, 0.1, CS_HOIST_ACCELERATING), CS_OK);
    return h;
}

// A plausible measurement of element i at sample k (each element sees different values).
void measurement(size_t i, int k, double* y)
{
    const double t = 0.01 * k;
    y[0] = 0.05 + 0.001 * static_cast<double>(i) + 0.02 * t;
    y[1] = 0.25 - 0.01 * t;
    y[2] = 0.003 * std::sin(3.0 * t + static_cast<double>(i));
}

TEST(StepBatch, EqualsSingleStepsBitForBit)
{
    static Slot batch_slots[kN], single_slots[kN];
    cs_controller_d* batch[kN];
    cs_controller_d* single[kN];
    for (size_t i = 0; i < kN; ++i) {
        const double k_theta = (i % 2 == 0) ? 0.2 : 0.0;
        batch[i] = make(batch_slots[i], k_theta);
        single[i] = make(single_slots[i], k_theta);
    }
    std::vector<double> y(3 * kN), u(2 * kN);
    int32_t status[kN];
    for (int k = 0; k < 300; ++k) {
        for (size_t i = 0; i < kN; ++i) {
            measurement(i, k, &y[3 * i]);
        }
        size_t first = 99;
        ASSERT_EQ(cs_step_batch_d(batch, y.data(), kN, u.data(), status, &first), CS_OK);
        EXPECT_EQ(first, kN);
        for (size_t i = 0; i < kN; ++i) {
            double u1[2];
            ASSERT_EQ(cs_step_d(single[i], y[3 * i], y[3 * i + 1], y[3 * i + 2], u1), CS_OK);
            EXPECT_EQ(status[i], CS_OK);
            ASSERT_EQ(std::memcmp(u1, &u[2 * i], sizeof u1), 0) << "element " << i << " k " << k;
            cs_signals_d sb, ss;
            ASSERT_EQ(cs_signals_get_d(batch[i], &sb), CS_OK);
            ASSERT_EQ(cs_signals_get_d(single[i], &ss), CS_OK);
            ASSERT_EQ(std::memcmp(&sb, &ss, sizeof sb), 0) << "element " << i << " k " << k;
        }
    }
    // The move is under way: the voltages are not all zero (the comparison is not vacuous).
    EXPECT_NE(u[0], 0.0);
}

TEST(StepBatch, StatusPerElementAndOthersStillStep)
{
    static Slot slots[3];
    cs_controller_d* h[3] = {make(slots[0], 0.2), nullptr, make(slots[2], 0.2)};
    double y[9] = {0.05, 0.25, 0.0, 0.05, 0.25, 0.0,
                   std::numeric_limits<double>::quiet_NaN(), 0.25, 0.0};
    double u[6] = {1, 1, 1, 1, 1, 1};
    int32_t status[3] = {-1, -1, -1};
    size_t first = 0;
    EXPECT_EQ(cs_step_batch_d(h, y, 3, u, status, &first), CS_ERR_NULL);
    EXPECT_EQ(first, 1U);
    EXPECT_EQ(status[0], CS_OK);
    EXPECT_EQ(status[1], CS_ERR_NULL);
    EXPECT_EQ(status[2], CS_FAULT);  // NaN measurement: safe state, 0 V
    EXPECT_EQ(u[2], 0.0);
    EXPECT_EQ(u[3], 0.0);
    EXPECT_EQ(u[4], 0.0);
    EXPECT_EQ(u[5], 0.0);
}

TEST(StepBatch, NullArraysStepNothing)
{
    static Slot slot;
    cs_controller_d* h[1] = {make(slot, 0.2)};
    double y[3] = {0.05, 0.25, 0.0};
    double u[2];
    size_t first = 7;
    EXPECT_EQ(cs_step_batch_d(nullptr, y, 1, u, nullptr, &first), CS_ERR_NULL);
    EXPECT_EQ(first, 0U);
    EXPECT_EQ(cs_step_batch_d(h, nullptr, 1, u, nullptr, nullptr), CS_ERR_NULL);
    EXPECT_EQ(cs_step_batch_d(h, y, 1, nullptr, nullptr, nullptr), CS_ERR_NULL);
    cs_signals_d s;
    ASSERT_EQ(cs_signals_get_d(h[0], &s), CS_OK);
    EXPECT_EQ(s.sample, 0U);  // never stepped
    EXPECT_EQ(cs_step_batch_d(h, y, 0, u, nullptr, &first), CS_OK);
    EXPECT_EQ(first, 0U);  // n = 0: nothing failed, first = n
}

TEST(StepBatch, FloatAndFixedMatchSingleSteps)
{
    alignas(64) static unsigned char sf[2][1 << 14];
    alignas(64) static unsigned char sq[2][1 << 14];
    cs_config_f cf = crane_servo_test::paper_config_as<cs_config_f>(0.5);
    cs_config_d cq = crane_servo_test::paper_config_as<cs_config_d>(0.5);
    cs_controller_f* f[2];
    cs_controller_q* q[2];
    for (int i = 0; i < 2; ++i) {
        ASSERT_EQ(cs_init_f(sf[i], sizeof sf[i], &cf, &f[i]), CS_OK) << cs_last_error();
        ASSERT_EQ(cs_init_q(sq[i], sizeof sq[i], &cq, &q[i]), CS_OK) << cs_last_error();
        ASSERT_EQ(cs_reset_f(f[i], 0.05F, 0.25F), CS_OK);
        ASSERT_EQ(cs_reset_q(q[i], 0.05, 0.25), CS_OK);
        ASSERT_EQ(cs_start_move_f(f[i], 0.45F, 0.1F, CS_HOIST_ACCELERATING), CS_OK);
        ASSERT_EQ(cs_start_move_q(q[i], 0.45, 0.1, CS_HOIST_ACCELERATING), CS_OK);
    }
    for (int k = 0; k < 100; ++k) {
        double yd[3];
        measurement(0, k, yd);
        const float yf[3] = {static_cast<float>(yd[0]), static_cast<float>(yd[1]),
                             static_cast<float>(yd[2])};
        float uf[2], uf1[2];
        double uq[2], uq1[2];
        ASSERT_EQ(cs_step_batch_f(f, yf, 1, uf, nullptr, nullptr), CS_OK);
        ASSERT_EQ(cs_step_f(f[1], yf[0], yf[1], yf[2], uf1), CS_OK);
        ASSERT_EQ(cs_step_batch_q(q, yd, 1, uq, nullptr, nullptr), CS_OK);
        ASSERT_EQ(cs_step_q(q[1], yd[0], yd[1], yd[2], uq1), CS_OK);
        ASSERT_EQ(std::memcmp(uf, uf1, sizeof uf), 0);
        ASSERT_EQ(std::memcmp(uq, uq1, sizeof uq), 0);
    }
}

}  // namespace

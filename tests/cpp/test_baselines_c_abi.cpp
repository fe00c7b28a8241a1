// The baselines' C ABI (crane_servo_baselines.h): caller storage, status codes, and the same
// numbers as the headers behind it.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "crane_servo/baselines/baselines.hpp"
#include "crane_servo/crane_servo_baselines.h"

namespace {

namespace bl = crane_servo::baselines;

struct Storage {
    explicit Storage(std::size_t size) : bytes(size + 64U) {}
    void* aligned(std::size_t offset = 0U)
    {
        const auto addr = reinterpret_cast<std::uintptr_t>(bytes.data());
        const std::size_t align = cs_bl_storage_align();
        return bytes.data() + ((align - addr % align) % align) + offset;
    }
    std::vector<unsigned char> bytes;
};

cs_bl_profile_settings_d settings(int32_t kind, int32_t follow)
{
    cs_bl_profile_settings_d s{};
    s.kind = kind;
    s.follow_rope = follow;
    s.accel_max = 0.0225;
    s.speed_max = 0.09;
    s.gravity = 9.81;
    s.ts = 0.01;
    s.n_final = 900;
    return s;
}

cs_bl_hoist_d trip1_hoist()
{
    cs_bl_hoist_d h{};
    h.l0 = 0.25;
    h.n_blend = 200;
    h.n_cruise = 0;
    h.accel = -0.20 / (200.0 * 200.0 * 0.01 * 0.01);
    h.start = 0;
    return h;
}

TEST(BaselinesCAbi, ShaperDesignIsTheHeaders)
{
    cs_bl_shaper_d out{};
    ASSERT_EQ(cs_bl_shaper_design_d(1, 0.25, 9.81, 0.01, &out), CS_OK);
    bl::Shaper<double> s{};
    ASSERT_TRUE(bl::design_shaper(bl::ShaperKind::kZvd, 0.25, 9.81, 0.01, s));
    ASSERT_EQ(out.count, s.count);
    for (int i = 0; i < s.count; ++i) {
        EXPECT_EQ(out.delay[i], s.delay[i]);
        EXPECT_EQ(out.weight[i], s.weight[i]);
    }
    EXPECT_EQ(cs_bl_shaper_design_d(2, 0.25, 9.81, 0.01, &out), CS_ERR_CONFIG);
    EXPECT_EQ(cs_bl_shaper_design_d(0, -1.0, 9.81, 0.01, &out), CS_ERR_CONFIG);
    EXPECT_EQ(cs_bl_shaper_design_d(0, 0.25, 9.81, 0.01, nullptr), CS_ERR_NULL);
}

TEST(BaselinesCAbi, ProfileIsTheHeadersAndLands)
{
    const auto s = settings(0, 1);
    const auto h = trip1_hoist();
    Storage mem(cs_bl_profile_size_d());
    cs_bl_profile_d* p = nullptr;
    ASSERT_EQ(cs_bl_profile_plan_d(mem.aligned(), cs_bl_profile_size_d(), &s, 0.45, &h, &p),
              CS_OK);
    std::vector<double> a(900);
    ASSERT_EQ(cs_bl_profile_next_d(p, a.size(), a.data()), CS_OK);
    double x = 0.0;
    double v = 0.0;
    for (double ai : a) {
        x = x + 0.01 * v;
        v = v + 0.01 * ai;
    }
    EXPECT_NEAR(x, 0.45, 1e-14);
    EXPECT_NEAR(v, 0.0, 1e-15);
}

TEST(BaselinesCAbi, StorageAndSettingsAreChecked)
{
    auto s = settings(1, 0);
    const auto h = trip1_hoist();
    Storage mem(cs_bl_profile_size_d());
    cs_bl_profile_d* p = nullptr;
    const std::size_t size = cs_bl_profile_size_d();
    EXPECT_EQ(cs_bl_profile_plan_d(nullptr, size, &s, 0.45, &h, &p), CS_ERR_NULL);
    EXPECT_EQ(cs_bl_profile_plan_d(mem.aligned(), size - 1U, &s, 0.45, &h, &p), CS_ERR_STORAGE);
    if (cs_bl_storage_align() > 1U) {
        EXPECT_EQ(cs_bl_profile_plan_d(mem.aligned(1U), size, &s, 0.45, &h, &p),
                  CS_ERR_STORAGE);
    }
    s.n_final = 50;  // no room for the shaper
    EXPECT_EQ(cs_bl_profile_plan_d(mem.aligned(), size, &s, 0.45, &h, &p), CS_ERR_CONFIG);
    s = settings(1, 2);
    EXPECT_EQ(cs_bl_profile_plan_d(mem.aligned(), size, &s, 0.45, &h, &p), CS_ERR_CONFIG);
    EXPECT_EQ(cs_bl_profile_next_d(nullptr, 1U, nullptr), CS_ERR_NULL);

    cs_bl_pid_gains_d g{};
    g.kp_x = 12.5;
    g.kp_v = 130.0;
    g.ki_ts = 17.0;
    g.alpha = 0.5;
    g.u_max = 24.0;
    g.ts = 0.01;
    Storage pm(cs_bl_pid_size_d());
    cs_bl_pid_d* pid = nullptr;
    ASSERT_EQ(cs_bl_pid_init_d(pm.aligned(), cs_bl_pid_size_d(), &g, &pid), CS_OK);
    double u_raw = 0.0;
    double u = 0.0;
    ASSERT_EQ(cs_bl_pid_step_d(pid, 1.0, 0.0, 0.0, &u_raw, &u, nullptr), CS_OK);
    EXPECT_EQ(u, 24.0);  // 1 m off: saturated
    EXPECT_EQ(u_raw, 130.0 * 12.5);
    g.alpha = 0.0;
    EXPECT_EQ(cs_bl_pid_init_d(pm.aligned(), cs_bl_pid_size_d(), &g, &pid), CS_ERR_CONFIG);

    cs_bl_lqr_table_d t{};
    t.count = 1;
    cs_bl_travel_d tr{};
    tr.u_max = 24.0;
    tr.ts = 0.01;
    Storage lm(cs_bl_lqr_size_d());
    cs_bl_lqr_d* lqr = nullptr;
    EXPECT_EQ(cs_bl_lqr_init_d(lm.aligned(), cs_bl_lqr_size_d(), &t, &tr, &lqr), CS_ERR_CONFIG);
    t.count = 2;
    t.length[0] = 0.1;
    t.length[1] = 0.2;
    ASSERT_EQ(cs_bl_lqr_init_d(lm.aligned(), cs_bl_lqr_size_d(), &t, &tr, &lqr), CS_OK);
    cs_bl_lqr_out_d out{};
    EXPECT_EQ(cs_bl_lqr_step_d(lqr, 0.0, 0.0, 0.0, 0.0, 0.15, 0.0, nullptr, nullptr),
              CS_ERR_NULL);
    EXPECT_EQ(cs_bl_lqr_step_d(lqr, 0.0, 0.0, 0.0, 0.0, 0.15, 0.0, &out, nullptr), CS_OK);
    EXPECT_EQ(out.u, 0.0);  // zero table: zero voltage
}

}  // namespace

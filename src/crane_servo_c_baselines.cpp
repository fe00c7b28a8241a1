// C ABI of the baseline controllers' parts (include/crane_servo/crane_servo_baselines.h), in
// double. Nothing is allocated (placement new into caller storage, aligned to
// cs_bl_storage_align()), nothing throws; a refused input is a status code.
#include "crane_servo/crane_servo_baselines.h"

#include <cmath>
#include <cstdint>
#include <new>

#include "crane_servo/baselines/baselines.hpp"

namespace bl = crane_servo::baselines;

struct cs_bl_profile_d {
    bl::ShapedTravelProfile<double> profile;
};

struct cs_bl_lqr_d {
    bl::LqrTravel<double> lqr;
};

struct cs_bl_pid_d {
    bl::PidAxis<double> pid;
};

namespace {

constexpr std::size_t kAlign = alignof(cs_bl_profile_d) > alignof(cs_bl_lqr_d)
                                   ? (alignof(cs_bl_profile_d) > alignof(cs_bl_pid_d)
                                          ? alignof(cs_bl_profile_d)
                                          : alignof(cs_bl_pid_d))
                                   : (alignof(cs_bl_lqr_d) > alignof(cs_bl_pid_d)
                                          ? alignof(cs_bl_lqr_d)
                                          : alignof(cs_bl_pid_d));

bool aligned(const void* p, std::size_t align)
{
    return reinterpret_cast<std::uintptr_t>(p) % align == 0U;
}

template <typename T>
int check_storage(void* storage, std::size_t size, T** out)
{
    if (storage == nullptr || out == nullptr) return CS_ERR_NULL;
    if (size < sizeof(T) || !aligned(storage, kAlign)) {
        return CS_ERR_STORAGE;
    }
    return CS_OK;
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

bool kind_ok(std::int32_t kind) { return kind == 0 || kind == 1; }

}  // namespace

extern "C" {

size_t cs_bl_storage_align(void) { return kAlign; }

int cs_bl_shaper_design_d(int32_t kind, double rope, double gravity, double ts,
                          cs_bl_shaper_d* out)
{
    if (out == nullptr) return CS_ERR_NULL;
    if (!kind_ok(kind)) return CS_ERR_CONFIG;
    bl::Shaper<double> s{};
    if (!bl::design_shaper(static_cast<bl::ShaperKind>(kind), rope, gravity, ts, s)) {
        return CS_ERR_CONFIG;
    }
    for (int i = 0; i < bl::Shaper<double>::kMaxImpulses; ++i) {
        out->delay[i] = i < s.count ? s.delay[i] : 0;
        out->weight[i] = i < s.count ? s.weight[i] : 0.0;
    }
    out->count = s.count;
    return CS_OK;
}

size_t cs_bl_profile_size_d(void) { return sizeof(cs_bl_profile_d); }

int cs_bl_profile_plan_d(void* storage, size_t size, const cs_bl_profile_settings_d* settings,
                         double distance, const cs_bl_hoist_d* hoist, cs_bl_profile_d** out)
{
    if (settings == nullptr || hoist == nullptr) return CS_ERR_NULL;
    const int st = check_storage(storage, size, out);
    if (st != CS_OK) return st;
    const cs_bl_profile_settings_d& c = *settings;
    if (!kind_ok(c.kind) || (c.follow_rope != 0 && c.follow_rope != 1) ||
        !finite_positive(c.accel_max) || !finite_positive(c.speed_max) ||
        !finite_positive(c.gravity) || !finite_positive(c.ts) || c.n_final < 2 ||
        c.n_final > (std::int64_t{1} << 31) || !std::isfinite(distance) ||
        !finite_positive(hoist->l0) || !std::isfinite(hoist->accel) || hoist->n_blend < 1 ||
        hoist->n_cruise < 0 || hoist->start < 0) {
        return CS_ERR_CONFIG;
    }
    bl::ShapedTravelProfile<double>::Settings s{};
    s.kind = static_cast<bl::ShaperKind>(c.kind);
    s.follow_rope = c.follow_rope == 1;
    s.accel_max = c.accel_max;
    s.speed_max = c.speed_max;
    s.gravity = c.gravity;
    s.ts = c.ts;
    s.n_final = c.n_final;
    bl::HoistSchedule<double> h{};
    h.l0 = hoist->l0;
    h.plan.n_blend = hoist->n_blend;
    h.plan.n_cruise = hoist->n_cruise;
    h.plan.accel = hoist->accel;
    h.start = hoist->start;
    cs_bl_profile_d* p = ::new (storage) cs_bl_profile_d{};
    if (!p->profile.plan(s, distance, h)) return CS_ERR_CONFIG;
    *out = p;
    return CS_OK;
}

int cs_bl_profile_next_d(cs_bl_profile_d* profile, size_t n, double* out)
{
    if (profile == nullptr || (n > 0U && out == nullptr)) return CS_ERR_NULL;
    for (size_t i = 0; i < n; ++i) out[i] = profile->profile.next();
    return CS_OK;
}

size_t cs_bl_lqr_size_d(void) { return sizeof(cs_bl_lqr_d); }

int cs_bl_lqr_init_d(void* storage, size_t size, const cs_bl_lqr_table_d* table,
                     const cs_bl_travel_d* travel, cs_bl_lqr_d** out)
{
    if (table == nullptr || travel == nullptr) return CS_ERR_NULL;
    const int st = check_storage(storage, size, out);
    if (st != CS_OK) return st;
    if (table->count < 2 || table->count > 16 || !finite_positive(travel->ts) ||
        !finite_positive(travel->u_max)) {
        return CS_ERR_CONFIG;
    }
    bl::LqrTable<double> t{};
    t.count = table->count;
    for (int i = 0; i < t.count; ++i) {
        t.length[i] = table->length[i];
        for (int r = 0; r < 4; ++r) {
            for (int c = 0; c < 4; ++c) t.a[i](r, c) = table->a[i][4 * r + c];
            t.b[i](r) = table->b[i][r];
            t.k[i](r) = table->k[i][r];
            t.l[i](r, 0) = table->l[i][2 * r];
            t.l[i](r, 1) = table->l[i][2 * r + 1];
        }
    }
    bl::TravelConstants<double> c{};
    c.phi = travel->phi;
    c.gamma = travel->gamma;
    c.lambda = travel->lambda;
    c.alpha1 = travel->alpha1;
    c.alpha2 = travel->alpha2;
    c.u_max = travel->u_max;
    c.ts = travel->ts;
    cs_bl_lqr_d* p = ::new (storage) cs_bl_lqr_d{};
    if (!p->lqr.configure(t, c)) return CS_ERR_CONFIG;
    p->lqr.reset(0.0);
    *out = p;
    return CS_OK;
}

int cs_bl_lqr_reset_d(cs_bl_lqr_d* lqr, double x0)
{
    if (lqr == nullptr) return CS_ERR_NULL;
    lqr->lqr.reset(x0);
    return CS_OK;
}

int cs_bl_lqr_step_d(cs_bl_lqr_d* lqr, double x_r, double v_r, double a_r, double y_x,
                     double y_l, double y_theta, cs_bl_lqr_out_d* out, double* estimate)
{
    if (lqr == nullptr || out == nullptr) return CS_ERR_NULL;
    const auto o = lqr->lqr.step(x_r, v_r, a_r, y_x, y_l, y_theta);
    out->u_ff = o.u_ff;
    out->u_fb = o.u_fb;
    out->u_raw = o.u_raw;
    out->u = o.u;
    out->friction = o.friction;
    if (estimate != nullptr) {
        for (int i = 0; i < 4; ++i) estimate[i] = lqr->lqr.estimate()(i);
    }
    return CS_OK;
}

size_t cs_bl_pid_size_d(void) { return sizeof(cs_bl_pid_d); }

int cs_bl_pid_init_d(void* storage, size_t size, const cs_bl_pid_gains_d* gains,
                     cs_bl_pid_d** out)
{
    if (gains == nullptr) return CS_ERR_NULL;
    const int st = check_storage(storage, size, out);
    if (st != CS_OK) return st;
    const cs_bl_pid_gains_d& g = *gains;
    if (!finite_positive(g.ts) || !finite_positive(g.u_max) || !std::isfinite(g.kp_x) ||
        !std::isfinite(g.kp_v) || !std::isfinite(g.ki_ts) || !(g.alpha > 0.0 && g.alpha <= 1.0)) {
        return CS_ERR_CONFIG;
    }
    bl::PidGains<double> pg{};
    pg.kp_x = g.kp_x;
    pg.kp_v = g.kp_v;
    pg.ki_ts = g.ki_ts;
    pg.alpha = g.alpha;
    pg.u_max = g.u_max;
    pg.ts = g.ts;
    cs_bl_pid_d* p = ::new (storage) cs_bl_pid_d{};
    p->pid.set_gains(pg);
    p->pid.reset(0.0);
    *out = p;
    return CS_OK;
}

int cs_bl_pid_reset_d(cs_bl_pid_d* pid, double integral)
{
    if (pid == nullptr) return CS_ERR_NULL;
    pid->pid.reset(integral);
    return CS_OK;
}

int cs_bl_pid_step_d(cs_bl_pid_d* pid, double p_r, double v_r, double y, double* u_raw,
                     double* u, double* speed)
{
    if (pid == nullptr || u_raw == nullptr || u == nullptr) return CS_ERR_NULL;
    const auto o = pid->pid.step(p_r, v_r, y);
    *u_raw = o.u_raw;
    *u = o.u;
    if (speed != nullptr) *speed = pid->pid.speed();
    return CS_OK;
}

}  // extern "C"

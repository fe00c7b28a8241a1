// The simulated crane of python/crane_servo/sim, one scenario, on plain doubles: a
// transliteration, operation for operation and in the same order, of
//   dynamics.CraneDynamics.rhs / holding_forces, friction.StickSlip (classify, events,
//   advance_rk4), friction.TanhFriction, integrators.rk4_fixed / rk4_locate,
//   plant.CranePlant._limits / step, encoders.Encoders.read,
// so that with -ffp-contract=off and the same libm (std::sin/cos/tanh are glibc's, as
// Python's math.*) every result is the same double. Change both or neither. What is not
// Python's is only the schedule: Plant::step_lanes steps several plants side by side, each
// lane doing exactly its own plant's operations.
#ifndef CRANE_SERVO_SIM_BATCH_PLANT_HPP
#define CRANE_SERVO_SIM_BATCH_PLANT_HPP

#include <cmath>
#include <cstdint>
#include <cstring>

#include "crane_servo_sim.h"

namespace crane_servo_sim {

// friction._MAX_EVENTS: mode switches handled per RK4 substep.
constexpr int kMaxEvents = 16;

struct Mode {
    int mx;
    int ml;
};

struct Args {  // StickSlip.mode_args / the arguments of CraneDynamics.rhs after the state
    double ux, ul, fx, fl;
    bool free_x, free_l;
};

class Plant {
public:
    Plant() = default;
    explicit Plant(const cs_sim_plant& p) : p_(&p) {}

    // CraneDynamics.rhs
    void rhs(const double* y, const Args& a, double* d) const
    {
        const double vx = y[1], l = y[2], vl = y[3], th = y[4], om = y[5];
        double s, c;
        sincos(th, s, c);
        double r1, r2;
        drive(l, vx, vl, s, c, om, a.ux, a.ul, r1, r2);
        double xdd, ldd;
        if (!a.free_x) {
            xdd = 0.0;
            ldd = a.free_l ? (r2 - a.fl) / p_->jl_eff : 0.0;
        } else {
            r1 -= a.fx;
            const double a11 = p_->jx + p_->mcx * s * s;
            if (!a.free_l) {
                xdd = r1 / a11;
                ldd = 0.0;
            } else {
                r2 -= a.fl;
                const double a12 = p_->mcx * s;
                const double a21 = p_->mcl * s;
                const double det = a11 * p_->jl_eff - a12 * a21;
                xdd = (r1 * p_->jl_eff - a12 * r2) / det;
                ldd = (a11 * r2 - a21 * r1) / det;
            }
        }
        const double thdd = -(c * xdd + 2.0 * vl * om + p_->g * s) / l;
        d[0] = vx;
        d[1] = xdd;
        d[2] = vl;
        d[3] = ldd;
        d[4] = om;
        d[5] = thdd;
    }

    // CraneDynamics.holding_forces
    void hold(const double* y, const Args& a, double& hx, double& hl) const
    {
        const double vx = y[1], l = y[2], vl = y[3], th = y[4], om = y[5];
        double s, c;
        sincos(th, s, c);
        double r1, r2;
        drive(l, vx, vl, s, c, om, a.ux, a.ul, r1, r2);
        if (!a.free_x) {
            if (!a.free_l) {
                hx = r1;
                hl = r2;
                return;
            }
            hx = r1 - p_->mcx * s * (r2 - a.fl) / p_->jl_eff;
            hl = 0.0;
            return;
        }
        if (!a.free_l) {
            hx = 0.0;
            hl = r2 - p_->mcl * s * (r1 - a.fx) / (p_->jx + p_->mcx * s * s);
            return;
        }
        hx = 0.0;
        hl = 0.0;
    }

    // The plant's right-hand side for tanh friction or none (plant.CranePlant._rhs).
    void smooth_rhs(const double* y, double ux, double ul, double* d) const
    {
        Args a{ux, ul, 0.0, 0.0, !p_->lock_travel, !p_->lock_hoist};
        if (p_->friction == 2) {
            a.fx = tanh_force(y[1], p_->kinetic[0], p_->kinetic[1]);
            a.fl = tanh_force(y[3], p_->kinetic[2], p_->kinetic[3]);
        }
        rhs(y, a, d);
    }

    // StickSlip.mode_args
    Args mode_args(double ux, double ul, int mx, int ml) const
    {
        const double fx = mx == 0 ? 0.0 : mx > 0 ? p_->kinetic[0] : -p_->kinetic[1];
        const double fl = ml == 0 ? 0.0 : ml > 0 ? p_->kinetic[2] : -p_->kinetic[3];
        return Args{ux, ul, fx, fl, mx != 0, ml != 0};
    }

    // one integrators.rk4_fixed substep on the mode's flow (stick-slip)
    void rk4_mode(const double* y, double h, const Args& a, double* out) const
    {
        rk4(y, h, out, [&](const double* z, double* d) { rhs(z, a, d); });
    }

    // CranePlant._limits (u already finite: it comes from the controller)
    void limits(double& ux, double& ul) const
    {
        const double lim = p_->u_max;
        if (p_->saturate) {
            ux = clip(ux, lim);
            ul = clip(ul, lim);
        }
        const double step = p_->pwm_step;
        if (step > 0) {
            ux = step * std::nearbyint(ux / step);
            ul = step * std::nearbyint(ul / step);
            if (p_->saturate) {
                ux = clip(ux, p_->pwm_top);
                ul = clip(ul, p_->pwm_top);
            }
        }
    }

    // CranePlant.step after _limits; false on a PlantError.
    bool step(double* y, double ux, double ul, double ts) const
    {
        const Plant* self = this;
        bool ok = false;
        step_lanes(1, &self, &y, &ux, &ul, ts, &ok);
        return ok;
    }

    // Plants over one ZOH interval side by side (count <= kLanes): lane l's operations are
    // exactly its own step's. One plant alone is latency-bound (each RK4 stage waits on the
    // last one's sin, cos and divisions); the lanes' stages alternate so that the CPU overlaps
    // their independent chains.
    static void step_lanes(int count, const Plant* const* plants, double* const* ys,
                           const double* ux, const double* ul, double ts, bool* ok);

    // Encoders.read at the state y; z: 3 standard normals (used when noisy).
    void read(const double* y, const double* z, double* out) const
    {
        const double q[3] = {y[0], y[2], y[4]};
        for (int i = 0; i < 3; ++i) {
            double raw = (q[i] - p_->zero[i]) / p_->resolution[i];
            if (p_->noisy) {
                raw = raw + p_->noise_std[i] * z[i];
            }
            const double quant = p_->quant_floor ? std::floor(raw) : std::nearbyint(raw);
            const auto counts = static_cast<std::int64_t>(quant);
            out[i] = p_->zero[i] + static_cast<double>(counts) * p_->resolution[i];
        }
    }

private:
    const cs_sim_plant* p_ = nullptr;
    mutable std::uint64_t trig_bits_ = 0;
    mutable double trig_s_ = 0.0, trig_c_ = 0.0;
    mutable bool have_trig_ = false;
    // sin and cos of the swing angle; the last pair is kept, because a substep's first RK4
    // stage, the stick-slip tests after the last one and the mode's classification all
    // evaluate them at the same angle (the same bits: -0.0 is not 0.0 here)
    void sincos(double th, double& s, double& c) const
    {
        std::uint64_t bits;
        std::memcpy(&bits, &th, sizeof bits);
        if (!have_trig_ || bits != trig_bits_) {
            trig_s_ = std::sin(th);
            trig_c_ = std::cos(th);
            trig_bits_ = bits;
            have_trig_ = true;
        }
        s = trig_s_;
        c = trig_c_;
    }

    static double clip(double v, double lim)
    {  // min(max(v, -lim), lim) with Python's tie rules
        const double a = (-lim > v) ? -lim : v;
        return (lim < a) ? lim : a;
    }

    double tanh_force(double v, double a1, double a2) const
    {  // TanhFriction force
        const double f = std::tanh(v * p_->inv_eps);
        return f * (f >= 0.0 ? a1 : a2);
    }

    void drive(double l, double vx, double vl, double s, double c, double om, double ux,
               double ul, double& r1, double& r2) const
    {
        const double cent = l * om * om + p_->g * c;
        r1 = p_->kx * ux - p_->bx * vx + p_->mcx * s * cent;
        r2 = p_->kl * ul - p_->bl * vl + p_->mcl * cent;
    }

    // one integrators.rk4_fixed substep (step_lanes has the lanes' copy of it)
    template <typename F>
    static void rk4(const double* y, double h, double* out, F f)
    {
        double a[6], b[6], c[6], d[6], t[6];
        const double h2 = 0.5 * h;
        const double h6 = h / 6.0;
        f(y, a);
        for (int i = 0; i < 6; ++i) t[i] = y[i] + h2 * a[i];
        f(t, b);
        for (int i = 0; i < 6; ++i) t[i] = y[i] + h2 * b[i];
        f(t, c);
        for (int i = 0; i < 6; ++i) t[i] = y[i] + h * c[i];
        f(t, d);
        for (int i = 0; i < 6; ++i) out[i] = y[i] + h6 * (a[i] + 2.0 * (b[i] + c[i]) + d[i]);
    }

    // ---- stick-slip (friction.StickSlip) ----------------------------------------------------
    bool locked(int i) const { return i == 0 ? p_->lock_travel != 0 : p_->lock_hoist != 0; }
    double pos_level(int i) const { return p_->levels[2 * i]; }
    double neg_level(int i) const { return p_->levels[2 * i + 1]; }

    // StickSlip.classify (snaps y's velocities of stuck axes)
    Mode classify(double* y, double ux, double ul, const int* hint) const
    {
        const double vst = p_->v_stick;
        int modes[2] = {0, 0};
        bool cand[2] = {false, false};
        for (int i = 0; i < 2; ++i) {
            const int h = hint[i];
            const double v = y[2 * i + 1];
            if (locked(i)) {
                modes[i] = 0;
            } else if (h == 1 || h == -1) {
                modes[i] = h;
            } else if (h != 0 || (-vst <= v && v <= vst)) {
                cand[i] = true;
            } else {
                modes[i] = v > 0.0 ? 1 : -1;
            }
        }
        if (!(cand[0] || cand[1])) {
            return Mode{modes[0], modes[1]};
        }
        const double orig[2] = {y[1], y[3]};
        if (cand[0]) y[1] = 0.0;
        if (cand[1]) y[3] = 0.0;
        for (int pass = 0; pass < 2; ++pass) {
            double forces[2];
            hold(y, mode_args(ux, ul, modes[0], modes[1]), forces[0], forces[1]);
            int best = -1;
            int best_d = 0;
            double best_excess = 0.0;
            for (int i = 0; i < 2; ++i) {
                if (!cand[i]) continue;
                const double pos = pos_level(i), neg = neg_level(i);
                const double f = forces[i];
                // Python's hint // 2: the direction it came to rest from (+-2), else 0
                const int banned = hint[i] == 2 ? 1 : hint[i] == -2 ? -1 : 0;
                int d;
                double excess;
                if (f > pos && banned != 1) {
                    d = 1;
                    excess = (f - pos) / p_->inertia[i];
                } else if (f < -neg && banned != -1) {
                    d = -1;
                    excess = (-neg - f) / p_->inertia[i];
                } else {
                    continue;
                }
                if (excess > best_excess) {
                    best = i;
                    best_excess = excess;
                    best_d = d;
                }
            }
            if (best < 0) break;
            modes[best] = best_d;
            cand[best] = false;
            if (orig[best] * best_d > 0.0) {
                y[2 * best + 1] = orig[best];
            }
        }
        return Mode{modes[0], modes[1]};
    }

    struct Event {
        int kind;  // 0 stops (m v), 1 breaks positive, 2 breaks negative
        int axis;
        int hint;
        int m;
    };

    // StickSlip.events, in the same order; returns the count (<= 4)
    int events(const Mode& mode, Event* out) const
    {
        int k = 0;
        const int ms[2] = {mode.mx, mode.ml};
        for (int i = 0; i < 2; ++i) {
            const int m = ms[i];
            if (m != 0) {
                out[k++] = Event{0, i, 2 * m, m};
            } else if (!locked(i)) {
                out[k++] = Event{1, i, 1, 0};
                out[k++] = Event{2, i, -1, 0};
            }
        }
        return k;
    }

    double event_value(const Event& e, const double* y, const Args& a) const
    {
        if (e.kind == 0) {
            return static_cast<double>(e.m) * y[2 * e.axis + 1];
        }
        double h[2];
        hold(y, a, h[0], h[1]);
        return e.kind == 1 ? pos_level(e.axis) - h[e.axis] : neg_level(e.axis) + h[e.axis];
    }

    // StickSlip._fired
    bool fired(const double* y1, const Mode& m, const Args& a) const
    {
        if ((m.mx != 0 && static_cast<double>(m.mx) * y1[1] < 0.0) ||
            (m.ml != 0 && static_cast<double>(m.ml) * y1[3] < 0.0)) {
            return true;
        }
        const bool sx = m.mx == 0 && !locked(0);
        const bool sl = m.ml == 0 && !locked(1);
        if (sx || sl) {
            double hx, hl;
            hold(y1, a, hx, hl);
            if (sx && !(-neg_level(0) <= hx && hx <= pos_level(0))) return true;
            if (sl && !(-neg_level(1) <= hl && hl <= pos_level(1))) return true;
        }
        return false;
    }

    // integrators.rk4_locate
    double locate(const double* y, double h, const Args& a, const Event& e, double g0,
                  double g1, const double* y1, double gtol, double ttol, double* y_out) const
    {
        double lo = 0.0, flo = g0, hi = h, fhi = g1;
        double yb[6], yc[6];
        for (int i = 0; i < 6; ++i) yb[i] = y1[i];
        int side = 0;
        for (int it = 0; it < 60; ++it) {
            if (hi - lo <= ttol) break;
            double c = (lo * fhi - hi * flo) / (fhi - flo);
            if (!(lo < c && c < hi)) c = 0.5 * (lo + hi);
            rk4_mode(y, c, a, yc);
            const double fc = event_value(e, yc, a);
            if (std::fabs(fc) <= gtol) {
                for (int i = 0; i < 6; ++i) y_out[i] = yc[i];
                return c;
            }
            if (fc < 0.0) {
                hi = c;
                fhi = fc;
                for (int i = 0; i < 6; ++i) yb[i] = yc[i];
                if (side == -1) flo *= 0.5;
                side = -1;
            } else {
                lo = c;
                flo = fc;
                if (side == 1) fhi *= 0.5;
                side = 1;
            }
        }
        for (int i = 0; i < 6; ++i) y_out[i] = yb[i];
        return hi;
    }

public:
    // One plant's StickSlip.advance_rk4 between its attempts: the mode, the hints of the last
    // switch, and the substep's events. A substep is prepare, one RK4 attempt over the whole
    // substep (the caller's: lanes run theirs side by side), then finish, which accepts the
    // attempt or locates the switches and completes the substep alone.
    class StickSlipRun {
    public:
        StickSlipRun() = default;
        StickSlipRun(const Plant& plant, double h, double ux, double ul)
            : plant_(&plant), h_(h), ttol_(1e-9 * h), ux_(ux), ul_(ul)
        {
        }

        Args prepare(double* y)
        {
            if (!have_mode_) {
                mode_ = plant_->classify(y, ux_, ul_, hints_);
                have_mode_ = true;
                hints_[0] = hints_[1] = 0;
            }
            return plant_->mode_args(ux_, ul_, mode_.mx, mode_.ml);
        }

        // y1 = rk4_mode(y, h, a) of the args prepare(y) returned; y advanced in place
        void finish(double* y, const double* y1_first, Args a)
        {
            double left = h_;
            double y1[6], ybest[6], ye[6];
            for (int i = 0; i < 6; ++i) y1[i] = y1_first[i];
            Event evs[4];
            for (int k = 0; k < kMaxEvents; ++k) {
                if (k > 0) {
                    a = prepare(y);
                    plant_->rk4_mode(y, left, a, y1);
                }
                if (!plant_->fired(y1, mode_, a)) {
                    for (int i = 0; i < 6; ++i) y[i] = y1[i];
                    return;
                }
                have_mode_ = false;
                double tau = left;
                for (int i = 0; i < 6; ++i) ybest[i] = y1[i];
                int which_axis = -1, which_hint = 0;
                const int ne = plant_->events(mode_, evs);
                for (int q = 0; q < ne; ++q) {
                    const Event& e = evs[q];
                    const double g1 = plant_->event_value(e, y1, a);
                    if (g1 >= 0.0) continue;
                    const double gtol = (e.hint == 2 || e.hint == -2)
                                            ? 1e-13
                                            : 1e-12 * plant_->pos_level(e.axis);
                    const double gy = plant_->event_value(e, y, a);
                    const double g0 = (0.0 > gy) ? 0.0 : gy;  // Python max(g(y), 0.0)
                    const double t_e = plant_->locate(y, left, a, e, g0, g1, y1, gtol, ttol_, ye);
                    if (which_axis < 0 || t_e < tau) {
                        tau = t_e;
                        for (int i = 0; i < 6; ++i) ybest[i] = ye[i];
                        which_axis = e.axis;
                        which_hint = e.hint;
                    }
                }
                for (int i = 0; i < 6; ++i) y[i] = ybest[i];
                if (which_axis >= 0) {  // StickSlip._switch
                    if (which_hint == 2 || which_hint == -2) y[2 * which_axis + 1] = 0.0;
                    hints_[which_axis] = which_hint;
                }
                left -= tau;
                if (left <= ttol_) return;
            }
            // too many switches: finish the substep in the last mode
            plant_->rk4_mode(y, left, plant_->mode_args(ux_, ul_, mode_.mx, mode_.ml), y1);
            for (int i = 0; i < 6; ++i) y[i] = y1[i];
        }

    private:
        const Plant* plant_ = nullptr;
        double h_ = 0.0, ttol_ = 0.0, ux_ = 0.0, ul_ = 0.0;
        int hints_[2] = {0, 0};
        bool have_mode_ = false;
        Mode mode_{0, 0};
    };
};

constexpr int kLanes = 4;

inline void Plant::step_lanes(int count, const Plant* const* plants, double* const* ys,
                              const double* ux, const double* ul, double ts, bool* ok)
{
    StickSlipRun runs[kLanes];
    Args args[kLanes];
    double h[kLanes], y[kLanes][6], y1[kLanes][6];
    int n_sub[kLanes];
    int most = 0;
    for (int l = 0; l < count; ++l) {
        const Plant& p = *plants[l];
        n_sub[l] = p.p_->n_sub;
        h[l] = ts / static_cast<double>(n_sub[l]);
        if (p.p_->friction == 1) runs[l] = StickSlipRun(p, h[l], ux[l], ul[l]);
        for (int i = 0; i < 6; ++i) y[l][i] = ys[l][i];
        most = n_sub[l] > most ? n_sub[l] : most;
    }
    for (int sub = 0; sub < most; ++sub) {
        int active[kLanes];
        int m = 0;
        for (int l = 0; l < count; ++l) {
            if (sub >= n_sub[l]) continue;
            active[m++] = l;
            if (plants[l]->p_->friction == 1) args[l] = runs[l].prepare(y[l]);
        }
        // rk4()'s substep, lane by lane within each stage: the same operations, written out
        // on the local arrays (one function for both, through pointers, measured 4-6 % slower
        // in two paired runs)
        double k1[kLanes][6], k2[kLanes][6], k3[kLanes][6], k4[kLanes][6], t[kLanes][6];
        const auto f = [&](int l, const double* z, double* d) {
            if (plants[l]->p_->friction == 1) {
                plants[l]->rhs(z, args[l], d);
            } else {
                plants[l]->smooth_rhs(z, ux[l], ul[l], d);
            }
        };
        for (int q = 0; q < m; ++q) f(active[q], y[active[q]], k1[q]);
        for (int q = 0; q < m; ++q) {
            const int l = active[q];
            for (int i = 0; i < 6; ++i) t[q][i] = y[l][i] + (0.5 * h[l]) * k1[q][i];
            f(l, t[q], k2[q]);
        }
        for (int q = 0; q < m; ++q) {
            const int l = active[q];
            for (int i = 0; i < 6; ++i) t[q][i] = y[l][i] + (0.5 * h[l]) * k2[q][i];
            f(l, t[q], k3[q]);
        }
        for (int q = 0; q < m; ++q) {
            const int l = active[q];
            for (int i = 0; i < 6; ++i) t[q][i] = y[l][i] + h[l] * k3[q][i];
            f(l, t[q], k4[q]);
        }
        for (int q = 0; q < m; ++q) {
            const int l = active[q];
            const double h6 = h[l] / 6.0;
            for (int i = 0; i < 6; ++i) {
                y1[l][i] = y[l][i] + h6 * (k1[q][i] + 2.0 * (k2[q][i] + k3[q][i]) + k4[q][i]);
            }
            if (plants[l]->p_->friction == 1) {
                runs[l].finish(y[l], y1[l], args[l]);
            } else {
                for (int i = 0; i < 6; ++i) y[l][i] = y1[l][i];
            }
        }
    }
    for (int l = 0; l < count; ++l) {
        bool finite = true;
        for (int i = 0; i < 6; ++i) {
            ys[l][i] = y[l][i];
            finite = finite && std::isfinite(y[l][i]);
        }
        ok[l] = finite && y[l][2] > 0;
    }
}

}  // namespace crane_servo_sim

#endif

// The batched closed loop (crane_servo_sim.h): per sample, every running scenario's encoders,
// one cs_step_batch_d over all controllers, then every plant over the ZOH interval, with the
// trip figures of crane_servo.experiments.metrics.trip_metrics accumulated on the way. The
// order of operations per scenario is crane_servo.experiments.closed_loop.run_loop's.
#include "crane_servo_sim.h"

#include <cmath>
#include <cstdint>

#include "batch_plant.hpp"
#include "crane_servo/crane_servo.h"
#include "pairwise_sum.hpp"

namespace {

using crane_servo_sim::Plant;

using crane_servo_sim::pairwise_add;
using crane_servo_sim::pairwise_combine;
using crane_servo_sim::pairwise_leaves;

enum Acc { kThMotion = 0, kThCorr, kErrX, kErrL, kUx, kUl };

inline void put_max(double& m, double v)
{  // numpy's maximum: the larger, NaN propagates
    if (v > m || std::isnan(v)) m = v;
}

}  // namespace

extern "C" {

size_t cs_sim_leaves_size(int32_t n_final, int32_t n_correction)
{
    return 2 * pairwise_leaves(static_cast<size_t>(n_final) + static_cast<size_t>(n_correction));
}

double cs_sim_pairwise_sum(const double* a, size_t n, double* leaves)
{
    if (n == 0) return 0.0;
    cs_sim_sum s{};
    for (size_t j = 0; j < n; ++j) pairwise_add(s, n, j, a[j], leaves);
    size_t next = 0;
    return pairwise_combine(n, leaves, next);
}

int32_t cs_sim_plant_step(const cs_sim_plant* p, double* y, double ux, double ul, double ts)
{
    const Plant plant(*p);
    plant.limits(ux, ul);
    return plant.step(y, ux, ul, ts) ? 0 : CS_SIM_PLANT_ERROR;
}

long cs_sim_advance(size_t n, const cs_sim_plant* plants, void** ctl, cs_sim_state* states,
                    const cs_sim_trip* trips, int32_t n_trips, double ts, int32_t n_final,
                    int32_t n_correction, cs_sim_normal_fn normal, void* const* bitgens,
                    size_t steps, cs_sim_sum* sums, double* leaves, cs_sim_metrics* metrics,
                    double* y, double* u, int32_t* status)
{
    if (plants == nullptr || ctl == nullptr || states == nullptr || trips == nullptr ||
        sums == nullptr || leaves == nullptr || metrics == nullptr || y == nullptr ||
        u == nullptr || status == nullptr || n_trips <= 0 || n_final <= 0 || n_correction < 0 || !(ts > 0)) {
        return -1;
    }
    for (size_t i = 0; i < n; ++i) {  // refused before anything moves
        const bool drawable = normal != nullptr && bitgens != nullptr && bitgens[i] != nullptr;
        if (plants[i].noisy && !drawable) return -1;
    }
    const int32_t n_trip = n_final + n_correction;
    const size_t leaves_size = cs_sim_leaves_size(n_final, n_correction);
    const long total = static_cast<long>(n_trip) * n_trips;
    auto** handles = reinterpret_cast<cs_controller_d**>(ctl);
    // the plants of a sample go kLanes at a time (Plant::step_lanes), each followed by its
    // scenario's end of sample: step count, the trip's figures at its last sample, status
    Plant lanes[crane_servo_sim::kLanes];
    const Plant* lane_ptr[crane_servo_sim::kLanes];
    double lane_u[2][crane_servo_sim::kLanes];
    double* lane_y[crane_servo_sim::kLanes];
    size_t lane_of[crane_servo_sim::kLanes];
    bool lane_ok[crane_servo_sim::kLanes];
    size_t queued = 0;
    for (int q = 0; q < crane_servo_sim::kLanes; ++q) lane_ptr[q] = &lanes[q];
    const auto step_queued = [&]() {
        Plant::step_lanes(static_cast<int>(queued), lane_ptr, lane_y, lane_u[0], lane_u[1], ts,
                          lane_ok);
        for (size_t q = 0; q < queued; ++q) {
            const size_t i = lane_of[q];
            cs_sim_state& st = states[i];
            const int32_t trip = st.k / n_trip, j = st.k % n_trip;
            st.k += 1;
            if (j == n_trip - 1) {
                const size_t nt = static_cast<size_t>(n_trip);
                double* lx = leaves + i * leaves_size;
                double* ll = lx + leaves_size / 2;
                cs_sim_metrics& m = metrics[i * static_cast<size_t>(n_trips) + trip];
                m.max_abs_theta_motion = st.acc[kThMotion];
                m.max_abs_theta_corr = st.acc[kThCorr];
                m.max_abs_err_x = st.acc[kErrX];
                m.max_abs_err_l = st.acc[kErrL];
                m.max_abs_u_x = st.acc[kUx];
                m.max_abs_u_l = st.acc[kUl];
                size_t next = 0;
                m.sum_sq_err_x = pairwise_combine(nt, lx, next);
                next = 0;
                m.sum_sq_err_l = pairwise_combine(nt, ll, next);
                m.end_x = st.y[0];
                m.end_l = st.y[2];
            }
            if (!lane_ok[q]) {
                st.status = CS_SIM_PLANT_ERROR;
                handles[i] = nullptr;
            } else if (st.k >= total) {
                st.status = CS_SIM_DONE;
                handles[i] = nullptr;
            }
        }
        queued = 0;
    };
    long done = 0;
    for (size_t s = 0; s < steps; ++s) {
        bool any = false;
        for (size_t i = 0; i < n; ++i) {  // encoders (and the trip start)
            cs_sim_state& st = states[i];
            if (st.status != CS_SIM_RUNNING || handles[i] == nullptr) {
                handles[i] = nullptr;
                y[3 * i] = y[3 * i + 1] = y[3 * i + 2] = 0.0;
                continue;
            }
            if (st.k >= total) {
                st.status = CS_SIM_DONE;
                handles[i] = nullptr;
                continue;
            }
            const int32_t trip = st.k / n_trip, j = st.k % n_trip;
            if (st.k == 0) {
                st.first_fault = -1;
                const cs_status r = cs_reset_d(handles[i], st.y[0], st.y[2]);
                if (r != CS_OK) {
                    st.status = CS_SIM_CONTROLLER_ERROR;
                    st.error_code = r;
                    handles[i] = nullptr;
                    continue;
                }
            }
            if (j == 0) {
                const cs_sim_trip& t = trips[i * static_cast<size_t>(n_trips) + trip];
                const cs_status r = cs_start_move_d(handles[i], t.x_target, t.l_target, t.zone);
                if (r != CS_OK) {
                    st.status = CS_SIM_CONTROLLER_ERROR;
                    st.error_code = r;
                    handles[i] = nullptr;
                    continue;
                }
                for (double& a : st.acc) a = 0.0;
            }
            double z[3] = {0.0, 0.0, 0.0};
            if (plants[i].noisy) {  // Generator.standard_normal((steps, 3))'s order
                for (double& v : z) v = normal(bitgens[i]);
            }
            Plant(plants[i]).read(st.y, z, &y[3 * i]);
            any = true;
        }
        if (!any) break;
        cs_step_batch_d(handles, y, n, u, status, nullptr);
        for (size_t i = 0; i < n; ++i) {  // signals, trip figures, plant
            if (handles[i] == nullptr) continue;
            cs_sim_state& st = states[i];
            if (status[i] != CS_OK && status[i] != CS_FAULT) {
                st.status = CS_SIM_CONTROLLER_ERROR;
                st.error_code = status[i];
                handles[i] = nullptr;
                continue;
            }
            cs_signals_d sig;
            cs_signals_get_d(handles[i], &sig);
            if (sig.faults != 0U && st.first_fault < 0) st.first_fault = st.k;
            st.faults |= sig.faults;
            const int32_t j = st.k % n_trip;
            // err ** 2 summed as numpy sums it (np.mean in trip_metrics)
            const size_t nt = static_cast<size_t>(n_trip);
            double* lx = leaves + i * leaves_size;
            double* ll = lx + leaves_size / 2;
            const double ex = (sig.x_rm[0] - st.y[0]) * 1e3;
            const double el = (sig.x_rm[2] - st.y[2]) * 1e3;
            pairwise_add(sums[2 * i], nt, static_cast<size_t>(j), ex * ex, lx);
            pairwise_add(sums[2 * i + 1], nt, static_cast<size_t>(j), el * el, ll);
            put_max(st.acc[j < n_final ? kThMotion : kThCorr], std::fabs(st.y[4]));
            put_max(st.acc[kErrX], std::fabs(ex));
            put_max(st.acc[kErrL], std::fabs(el));
            put_max(st.acc[kUx], std::fabs(sig.u[0]));
            put_max(st.acc[kUl], std::fabs(sig.u[1]));
            const size_t q = queued++;
            lanes[q] = Plant(plants[i]);
            lane_u[0][q] = u[2 * i];
            lane_u[1][q] = u[2 * i + 1];
            lanes[q].limits(lane_u[0][q], lane_u[1][q]);
            lane_y[q] = st.y;
            lane_of[q] = i;
            if (queued == crane_servo_sim::kLanes) step_queued();
        }
        step_queued();
        done += 1;
    }
    return done;
}

}  // extern "C"

/*
 * crane_servo_sim: the compiled batched closed loop of the Monte Carlo sweeps (issue 11).
 *
 * N independent scenarios, each its own plant (every parameter may differ) and its own
 * controller (a cs_controller_d of libcrane_servo), stepped together sample by sample:
 * encoders -> cs_step_batch_d -> plant over the zero-order-hold interval. The plant is a
 * transliteration of python/crane_servo/sim (CranePlant with RK4: stick-slip friction with its
 * event location, tanh friction or none; locks, saturation, PWM rounding, encoder
 * quantisation and noise), operation for operation, built with -ffp-contract=off and the same
 * libm, so each row is bit-identical to crane_servo.experiments.paper.run_scenario
 * (tests/python/test_batch_plant.py). Host only; nothing is allocated: all arrays are the
 * caller's. Python: crane_servo.experiments.batch.
 *
 * The part between the cffi markers is plain declarations (cffi reads it).
 */
#ifndef CRANE_SERVO_SIM_H
#define CRANE_SERVO_SIM_H

#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define CS_SIM_API __attribute__((visibility("default")))
#else
#define CS_SIM_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* cffi:begin */
/* One scenario's plant. The constants are computed by the caller exactly as
 * crane_servo.sim.dynamics / friction / plant compute them (crane_servo.experiments.batch does). */
typedef struct cs_sim_plant {
    double g, jx, jl_eff, kx, kl, bx, bl, mcx, mcl;  /* eqs (6)-(8); b* = 0 without damping */
    double u_max;                 /* saturation limit [V] */
    double pwm_step;              /* 0: no PWM rounding */
    double pwm_top;               /* largest PWM level within u_max (saturate and pwm_step) */
    int32_t saturate;
    int32_t friction;             /* 0 none, 1 stick-slip, 2 tanh */
    int32_t lock_travel, lock_hoist;
    double levels[4];             /* stick-slip breakaway: +x, -x, +l, -l */
    double kinetic[4];            /* alpha1_x, alpha2_x, alpha1_l, alpha2_l */
    double inertia[2];            /* J_x, J_l */
    double v_stick;
    double inv_eps;               /* tanh: 1 / v_eps */
    int32_t n_sub;                /* RK4 substeps per sample */
    int32_t quant_floor;          /* encoders: 0 round (half to even), 1 floor */
    int32_t noisy;                /* 1: add noise_std * the caller's normals before quantising */
    int32_t pad_;
    double resolution[3], zero[3], noise_std[3];
} cs_sim_plant;

/* One trip of a scenario. */
typedef struct cs_sim_trip {
    double x_target, l_target;
    int32_t zone;                 /* cs_hoist_zone */
    int32_t pad_;
} cs_sim_trip;

/* Status of a scenario (cs_sim_state.status). */
enum {
    CS_SIM_RUNNING = 0,
    CS_SIM_DONE = 1,
    CS_SIM_PLANT_ERROR = 2,       /* rope length <= 0 or a non-finite state (PlantError) */
    CS_SIM_CONTROLLER_ERROR = 3   /* a controller call returned neither CS_OK nor CS_FAULT */
};

/* Where a scenario is; set y (the initial state) and zero the rest before the first call. */
typedef struct cs_sim_state {
    double y[6];                  /* plant state x, v_x, l, v_l, theta, omega */
    int32_t k;                    /* samples done */
    int32_t status;               /* CS_SIM_* */
    uint32_t faults;              /* OR of the controller's fault bits */
    int32_t first_fault;          /* sample of the first fault, -1 for none (set at k = 0) */
    int32_t error_code;           /* the controller status of CS_SIM_CONTROLLER_ERROR */
    int32_t pad_;
    double acc[6];                /* running maxima of the current trip (see cs_sim_metrics) */
} cs_sim_state;

/* The figures of one trip, from which crane_servo.experiments.batch builds TripMetrics. */
typedef struct cs_sim_metrics {
    double max_abs_theta_motion;  /* max |theta| over j < n_final [rad] */
    double max_abs_theta_corr;    /* max |theta| over j >= n_final [rad] */
    double max_abs_err_x, max_abs_err_l;  /* max |(x_rm - x) 1e3| [mm] */
    double max_abs_u_x, max_abs_u_l;      /* [V] */
    double sum_sq_err_x, sum_sq_err_l;    /* numpy's pairwise sum of err^2 over the trip */
    double end_x, end_l;          /* plant state after the trip's last sample */
} cs_sim_metrics;

/* A running float64 sum in numpy's pairwise order (src/sim/pairwise_sum.hpp). */
typedef struct cs_sim_sum {
    double r[8];                  /* the current block's 8 accumulators */
    double res;                   /* the current block's sum */
    int32_t leaves;               /* finished blocks */
    int32_t pad_;
} cs_sim_sum;

/* A standard normal drawn from a generator's state: numpy's
 * `double random_standard_normal(bitgen_t *)`, which numpy.random._generator exports (numpy's
 * C interface for extending numpy.random), so that the kernel draws the very stream
 * Generator.standard_normal would. */
typedef double (*cs_sim_normal_fn)(void* bitgen);

/* Advance n scenarios by up to `steps` samples (all scenarios are at the same k). Trips have
 * n_final + n_correction samples each, n_trips of them per scenario (trips: n x n_trips).
 * ctl[n] is scratch the caller owns: its handles are stepped through cs_step_batch_d and the
 * entry of a scenario that stops is set to NULL. normal, bitgens[n]: the encoder noise, three
 * draws per sample from bitgens[i] for each noisy plant (both may be NULL when none is). sums (2 n) and leaves (n x cs_sim_leaves_size(n_final,
 * n_correction)) hold the running sums of the squared tracking errors, kept between calls,
 * zeroed before the first. metrics: n x n_trips, written at the end of each trip. y: n x 3,
 * u: n x 2, status: n, scratch. Returns the number of samples advanced, -1 on a bad
 * argument. */
CS_SIM_API long cs_sim_advance(size_t n, const cs_sim_plant* plants, void** ctl,
                               cs_sim_state* states, const cs_sim_trip* trips, int32_t n_trips,
                               double ts, int32_t n_final, int32_t n_correction,
                               cs_sim_normal_fn normal, void* const* bitgens, size_t steps,
                               cs_sim_sum* sums, double* leaves, cs_sim_metrics* metrics,
                               double* y, double* u, int32_t* status);
/* Doubles of `leaves` per scenario: the block sums of both axes' squared errors of a trip. */
CS_SIM_API size_t cs_sim_leaves_size(int32_t n_final, int32_t n_correction);

/* numpy's pairwise float64 sum (np.add.reduce of a contiguous array) of a[n] computed as the
 * kernel does, value by value; leaves: scratch of cs_sim_leaves_size(n, 0) / 2 doubles. For
 * the tests. */
CS_SIM_API double cs_sim_pairwise_sum(const double* a, size_t n, double* leaves);
/* One plant sample: hold u over ts (saturation, PWM, RK4 with events) from y; 0 or
 * CS_SIM_PLANT_ERROR. For the tests (each row against CranePlant.step). */
CS_SIM_API int32_t cs_sim_plant_step(const cs_sim_plant* p, double* y, double ux, double ul,
                                     double ts);
/* cffi:end */

#ifdef __cplusplus
}
#endif

#endif /* CRANE_SERVO_SIM_H */

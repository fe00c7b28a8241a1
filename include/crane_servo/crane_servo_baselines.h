/*
 * crane_servo baselines C ABI (double): the input shaper, the shaped travel profile, the
 * LQR travel law and the PID axis of include/crane_servo/baselines/, for the Python harness
 * (python/crane_servo/controller/baselines/binding.py checks them against the Python twins)
 * and for C programs. The caller owns all storage (sizes from cs_bl_*_size()); nothing is
 * allocated. Every call returns a cs_status value of crane_servo.h: CS_OK (0), CS_ERR_NULL
 * (1) for a NULL pointer, CS_ERR_STORAGE (2) for storage too small or misaligned (align to
 * cs_bl_storage_align()), CS_ERR_CONFIG (3) for refused settings. Units: metres, seconds,
 * radians, volts.
 *
 * The part between the cffi markers is plain declarations so that cffi can parse it as it is.
 */
#ifndef CRANE_SERVO_BASELINES_H
#define CRANE_SERVO_BASELINES_H

#include <stddef.h>
#include <stdint.h>

#include "crane_servo/crane_servo.h"

#ifdef __cplusplus
extern "C" {
#endif

/* cffi:begin */
/* Alignment the storage of cs_bl_*_init / plan needs. */
CS_API size_t cs_bl_storage_align(void);

/* Impulses of a shaper: delays [samples] and weights, `count` of at most 6 used. */
typedef struct cs_bl_shaper_d {
    int32_t delay[6];
    double weight[6];
    int32_t count;
} cs_bl_shaper_d;

/* kind: 0 = ZV, 1 = ZVD. Shaper of a pendulum of `rope` m (w = sqrt(g / l)). */
CS_API int cs_bl_shaper_design_d(int32_t kind, double rope, double gravity, double ts,
                                 cs_bl_shaper_d* out);

/* The hoist reference of a move: rope length l0 at its start, its LSPB (n_blend samples of
 * +accel, n_cruise of 0, n_blend of -accel) from sample `start`. */
typedef struct cs_bl_hoist_d {
    double l0;
    int64_t n_blend;
    int64_t n_cruise;
    double accel;
    int64_t start;
} cs_bl_hoist_d;

typedef struct cs_bl_profile_settings_d {
    int32_t kind;         /* 0 = ZV, 1 = ZVD */
    int32_t follow_rope;  /* 0: shaper of the rope length at the start; 1: of each sample's */
    double accel_max;
    double speed_max;
    double gravity;
    double ts;
    int64_t n_final;      /* t_f in samples: the shaped move ends by then */
} cs_bl_profile_settings_d;

typedef struct cs_bl_profile_d cs_bl_profile_d;
CS_API size_t cs_bl_profile_size_d(void);
/* Plan the shaped travel acceleration of a move of `distance` (CS_ERR_CONFIG if refused). */
CS_API int cs_bl_profile_plan_d(void* storage, size_t size,
                                const cs_bl_profile_settings_d* settings, double distance,
                                const cs_bl_hoist_d* hoist, cs_bl_profile_d** out);
/* The next sample's shaped acceleration; `n` samples into out[0..n). */
CS_API int cs_bl_profile_next_d(cs_bl_profile_d* profile, size_t n, double* out);

/* LQR gain table, row i for rope length[i] (increasing, count 2..16): a[i] 4x4 row-major,
 * b[i] 4, k[i] 4, l[i] 4x2 row-major. */
typedef struct cs_bl_lqr_table_d {
    int32_t count;
    double length[16];
    double a[16][16];
    double b[16][4];
    double k[16][4];
    double l[16][8];
} cs_bl_lqr_table_d;

typedef struct cs_bl_travel_d {
    double phi, gamma, lambda;  /* the paper's feedforward of the travel axis (eq 20) */
    double alpha1, alpha2;      /* Coulomb friction (eq 17) */
    double u_max, ts;
} cs_bl_travel_d;

/* u_ff, u_fb, u_raw, u (applied) and the friction f_c of a step */
typedef struct cs_bl_lqr_out_d {
    double u_ff, u_fb, u_raw, u, friction;
} cs_bl_lqr_out_d;

typedef struct cs_bl_lqr_d cs_bl_lqr_d;
CS_API size_t cs_bl_lqr_size_d(void);
CS_API int cs_bl_lqr_init_d(void* storage, size_t size, const cs_bl_lqr_table_d* table,
                            const cs_bl_travel_d* travel, cs_bl_lqr_d** out);
CS_API int cs_bl_lqr_reset_d(cs_bl_lqr_d* lqr, double x0);
/* One step on the reference (x_r, v_r, a_r); estimate[4] after it (may be NULL). */
CS_API int cs_bl_lqr_step_d(cs_bl_lqr_d* lqr, double x_r, double v_r, double a_r, double y_x,
                            double y_l, double y_theta, cs_bl_lqr_out_d* out,
                            double* estimate);

typedef struct cs_bl_pid_gains_d {
    double kp_x, kp_v, ki_ts, alpha, u_max, ts;
} cs_bl_pid_gains_d;

typedef struct cs_bl_pid_d cs_bl_pid_d;
CS_API size_t cs_bl_pid_size_d(void);
CS_API int cs_bl_pid_init_d(void* storage, size_t size, const cs_bl_pid_gains_d* gains,
                            cs_bl_pid_d** out);
CS_API int cs_bl_pid_reset_d(cs_bl_pid_d* pid, double integral);
/* One step: u_raw and the applied u; speed = the filtered speed after it (may be NULL). */
CS_API int cs_bl_pid_step_d(cs_bl_pid_d* pid, double p_r, double v_r, double y,
                            double* u_raw, double* u, double* speed);
/* cffi:end */

#ifdef __cplusplus
}
#endif

#endif /* CRANE_SERVO_BASELINES_H */

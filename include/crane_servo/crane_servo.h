/*
 * crane_servo C ABI: the discrete-time overhead-crane servo controller behind plain C.
 *
 * The caller owns all storage: ask cs_storage_size_*() for the bytes a controller needs,
 * hand that memory (aligned to cs_storage_align()) to cs_init_*(), and nothing is allocated.
 * Every call returns a cs_status; on any status other than CS_OK, cs_last_error() tells why.
 * The step semantics are those of docs/algorithm.md. Units: metres, seconds, radians, volts.
 *
 * Call order: cs_init_*() (validates and configures), cs_reset_*() (initial positions; needed
 * before the first move or step, CS_ERR_NOT_READY otherwise), then any number of
 * cs_start_move_*() / cs_step_*(). There is no destroy call: the storage may simply be dropped.
 * A handle is used by one thread at a time; the last-error text is per thread (on bare-metal
 * builds, CRANE_SERVO_BARE_METAL, it is a single static).
 *
 * The part between the cffi markers is plain declarations so that cffi can parse it as it is.
 */
#ifndef CRANE_SERVO_H
#define CRANE_SERVO_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32) && defined(CRANE_SERVO_BUILDING_SHARED)
#define CS_API __declspec(dllexport)
#elif defined(__GNUC__)
#define CS_API __attribute__((visibility("default")))
#else
#define CS_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* cffi:begin */
typedef enum cs_status {
    CS_OK = 0,              /* success */
    CS_ERR_NULL = 1,        /* a required pointer was NULL */
    CS_ERR_STORAGE = 2,     /* storage too small or misaligned */
    CS_ERR_CONFIG = 3,      /* configuration refused (see cs_last_error) */
    CS_ERR_NOT_READY = 4,   /* handle not initialised */
    CS_ERR_BUSY = 5,        /* a move is still running */
    CS_ERR_MOVE = 6,        /* move refused (target or profile) */
    CS_FAULT = 7            /* measurement fault: 0 V commanded, latched until reset */
} cs_status;

/* Bits of cs_signals.faults (why the controller is in its safe state). */
enum {
    CS_FAULT_NONFINITE = 1,     /* a measurement was NaN or infinite */
    CS_FAULT_ROPE_LENGTH = 2,   /* rope length <= 0 or outside [rope_min, rope_max] */
    CS_FAULT_SWING_ANGLE = 4,   /* |theta| >= swing_limit (theorem condition i) */
    CS_FAULT_LATCHED = 8,       /* an earlier step faulted; reset to clear */
    CS_FAULT_TRAVEL_POSITION = 16 /* travel position outside the plausible range: |x| > 1e4 m
                                     (IEEE); outside the position format (fixed point) */
};

/* Bits of cs_signals.flags (information, not faults). */
enum {
    CS_FLAG_SAT_X = 1,          /* travel voltage clipped to u_max */
    CS_FLAG_SAT_L = 2,          /* hoist voltage clipped to u_max */
    CS_FLAG_MOVING = 4,         /* a move is active */
    CS_FLAG_SWING_DAMPING = 8,  /* swing damping acted in this step (motion phase) */
    CS_FLAG_CORRECTION = 16,    /* in the t_p correction phase */
    CS_FLAG_FIXED_SATURATED = 32 /* fixed point (_q): a value of this step was clamped to the
                                    range of its Q format (the step still ran; see
                                    docs/algorithm.md "Fixed-point saturation") */
};

typedef enum cs_hoist_zone {
    CS_HOIST_ACCELERATING = 0,  /* hoist profile at the start of the move */
    CS_HOIST_DECELERATING = 1   /* hoist profile ending at t_f */
} cs_hoist_zone;

/* How a move corrects the travel reference after t_f (cs_config_*.correction). */
typedef enum cs_correction {
    CS_CORRECTION_PAPER = 0,    /* the paper's t_p correction (velocity set at t_f, t_f + t_p/2) */
    CS_CORRECTION_SMOOTH = 1    /* smooth exact-landing move, swing damping on in its first half;
                                 * needs n_correction >= 8 (docs/algorithm.md "A move") */
} cs_correction;

/* Which servo law runs (cs_config_*.mode; docs/enhanced_mode.md). */
typedef enum cs_mode {
    CS_MODE_PAPER = 0,          /* the paper's law (the zero-initialised value) */
    CS_MODE_ENHANCED = 1        /* swing observer + regulator through t_p, disturbance states;
                                 * needs correction = CS_CORRECTION_SMOOTH; not in _q */
} cs_mode;

/* Gains of the enhanced mode (all 0 and unused in the paper's mode). */
typedef struct cs_enhanced_d {
    double obs_theta;           /* swing observer gain, angle row */
    double obs_omega;           /* swing observer gain, rate row [1/s] */
    double k_angle;             /* swing regulator [m/s^2 per rad] */
    double k_rate;              /* [m/s] */
    double k_excursion;         /* pull of the reference back to the plan [1/s^2] */
    double k_excursion_rate;    /* [1/s] */
    double travel_l_pos;        /* augmented travel observer rows: position, velocity, */
    double travel_l_vel;
    double travel_l_dist;       /* disturbance */
    double hoist_l_pos;         /* the same for the hoist */
    double hoist_l_vel;
    double hoist_l_dist;
    double dist_max;            /* bound on each disturbance estimate (> 0) */
} cs_enhanced_d;

typedef struct cs_enhanced_f {
    float obs_theta;
    float obs_omega;
    float k_angle;
    float k_rate;
    float k_excursion;
    float k_excursion_rate;
    float travel_l_pos;
    float travel_l_vel;
    float travel_l_dist;
    float hoist_l_pos;
    float hoist_l_vel;
    float hoist_l_dist;
    float dist_max;
} cs_enhanced_f;

typedef enum cs_phase {
    CS_PHASE_IDLE = 0,          /* holding the last reference */
    CS_PHASE_MOTION = 1,        /* t < t_f */
    CS_PHASE_CORRECTION = 2     /* t_f <= t < t_f + t_p */
} cs_phase;

/* One axis (travel or hoist), double precision. */
typedef struct cs_axis_config_d {
    double a;           /* exp(-B Ts / J) */
    double b;           /* K (1 - a) / B          [m/s per V] */
    double bd;          /* (1 - a) / B            [m/s per unit force] */
    double k_pos;       /* state feedback, position  [V/m] */
    double k_vel;       /* state feedback, velocity  [V/(m/s)] */
    double l_pos;       /* observer gain, position row */
    double l_vel;       /* observer gain, velocity row [1/s] */
    double c;           /* r_g * R_p, crane force scaling [m] */
    double alpha1;      /* Coulomb friction, positive motion */
    double alpha2;      /* Coulomb friction, negative motion */
    double u_max;       /* voltage limit [V] */
    double accel_max;   /* trajectory acceleration limit [m/s^2] */
    double speed_max;   /* trajectory speed limit [m/s] */
} cs_axis_config_d;

typedef struct cs_config_d {
    double ts;                  /* sample time [s] */
    double mass;                /* load mass [kg] */
    double gravity;             /* [m/s^2] */
    double k_theta;             /* swing damping gain [m/s] */
    double rope_min;            /* valid rope length range [m] */
    double rope_max;            /* (its upper end) */
    double swing_limit;         /* fault when |theta| >= this [rad], <= pi/2 */
    uint32_t n_final;           /* t_f in samples */
    uint32_t n_correction;      /* t_p in samples (even) */
    int32_t enforce_passivity;  /* 1: refuse k_theta < 1.5 * hoist.speed_max */
    cs_axis_config_d travel;    /* trolley travel x */
    cs_axis_config_d hoist;     /* rope length l */
    int32_t correction;         /* cs_correction (0, the zero-initialised value: the paper's) */
    int32_t mode;               /* cs_mode (0: the paper's) */
    cs_enhanced_d enhanced;     /* gains of CS_MODE_ENHANCED */
} cs_config_d;

/* Every signal of the last step: states as they were when the step began (x_rm after that
 * sample's t_p correction, docs/algorithm.md step 1, i.e. the state the step computed with).
 * All zero before the first step; on a fault only sample, phase, faults, flags, y, x_rm and
 * x_hat are set (the rest is 0). */
typedef struct cs_signals_d {
    uint32_t sample;        /* index j within the move */
    int32_t phase;          /* cs_phase */
    uint32_t faults;        /* CS_FAULT_* bits */
    uint32_t flags;         /* CS_FLAG_* bits */
    double y[3];            /* measurements x, l, theta */
    double dtheta;          /* backward-difference swing rate [rad/s] */
    double a_r[2];          /* trajectory accelerations x, l */
    double u_c[2];          /* command accelerations x, l */
    double x_rm[4];         /* reference model x, v_x, l, v_l */
    double x_hat[4];        /* estimate x, v_x, l, v_l */
    double fd_hat[2];       /* computed disturbance x, l */
    double u_ff[2];         /* feedforward [V] */
    double u_fb[2];         /* feedback [V] */
    double u_raw[2];        /* u_ff + u_fb before saturation [V] */
    double u[2];            /* applied voltage [V] */
} cs_signals_d;

/* The same in single precision. */
typedef struct cs_axis_config_f {
    float a;
    float b;
    float bd;
    float k_pos;
    float k_vel;
    float l_pos;
    float l_vel;
    float c;
    float alpha1;
    float alpha2;
    float u_max;
    float accel_max;
    float speed_max;
} cs_axis_config_f;

typedef struct cs_config_f {
    float ts;
    float mass;
    float gravity;
    float k_theta;
    float rope_min;
    float rope_max;
    float swing_limit;
    uint32_t n_final;
    uint32_t n_correction;
    int32_t enforce_passivity;
    cs_axis_config_f travel;
    cs_axis_config_f hoist;
    int32_t correction;
    int32_t mode;
    cs_enhanced_f enhanced;
} cs_config_f;

typedef struct cs_signals_f {
    uint32_t sample;
    int32_t phase;
    uint32_t faults;
    uint32_t flags;
    float y[3];
    float dtheta;
    float a_r[2];
    float u_c[2];
    float x_rm[4];
    float x_hat[4];
    float fd_hat[2];
    float u_ff[2];
    float u_fb[2];
    float u_raw[2];
    float u[2];
} cs_signals_f;

/* A reference sample of a user's trajectory (cs_step_with_reference_*): what the servo law
 * tracks in that step instead of the planned move. */
typedef struct cs_reference_d {
    double x_r[4];          /* reference state x, v_x, l, v_l */
    double a_r[2];          /* reference accelerations x, l (feedforward) */
    int32_t phase;          /* cs_phase reported in the signals and flags */
    int32_t swing_damping;  /* 1: u_cx = a_xr + k_theta dtheta / cos(theta) in this step */
} cs_reference_d;

typedef struct cs_reference_f {
    float x_r[4];
    float a_r[2];
    int32_t phase;
    int32_t swing_damping;
} cs_reference_f;

typedef struct cs_controller_d cs_controller_d;
typedef struct cs_controller_f cs_controller_f;

/* Library version, e.g. "0.1.0". */
CS_API const char* cs_version(void);
/* Text of the last error of this thread (empty after success). */
CS_API const char* cs_last_error(void);
/* Name of a status code (a cs_status; any other value gives "CS_UNKNOWN"). Enum-valued
 * parameters of this ABI are plain ints, so that an out-of-range value is defined behaviour
 * (checked, refused) in C++ and C alike. */
CS_API const char* cs_status_name(int status);
/* Alignment that controller storage must have (bytes). */
CS_API size_t cs_storage_align(void);

/* Bytes of storage a controller needs (_d; _f and _q likewise). */
CS_API size_t cs_storage_size_d(void);
/* Validate `config` and build a controller in `storage`; *out points into storage (NULL on
 * failure). CS_ERR_STORAGE if size < cs_storage_size_d() or storage is not aligned to
 * cs_storage_align(). */
CS_API cs_status cs_init_d(void* storage, size_t size, const cs_config_d* config,
                           cs_controller_d** out);
/* Check a configuration without building anything. */
CS_API cs_status cs_validate_d(const cs_config_d* config);
/* Reference model and estimate := [x0, 0, l0, 0], no move, faults cleared. Aborts a running
 * move. CS_ERR_MOVE if x0 or l0 is not finite, l0 is outside [rope_min, rope_max] or
 * |x0| > 1e4 m (the travel limit; fixed point: the position format). */
CS_API cs_status cs_reset_d(cs_controller_d* ctl, double x0, double l0);
/* Start a trip from the current reference position. CS_ERR_BUSY while a move runs,
 * CS_ERR_MOVE if a target is not finite, |x_target| > 1e4 m, l_target is outside
 * [rope_min, rope_max], zone is not a cs_hoist_zone value, a profile does not fit in n_final
 * samples, or (fixed point) the distance or the planned acceleration does not fit its
 * format. */
CS_API cs_status cs_start_move_d(cs_controller_d* ctl, double x_target, double l_target,
                                 int zone);
/* One control step from the measurements; writes the applied voltages u[2] ({0, 0} on any
 * status but CS_OK). CS_FAULT: bad measurement now or earlier (latched until reset). */
CS_API cs_status cs_step_d(cs_controller_d* ctl, double y_x, double y_l, double y_theta,
                           double* u);
/* Signals of the last step (see cs_signals_d). */
CS_API cs_status cs_signals_get_d(const cs_controller_d* ctl, cs_signals_d* out);
/* Run n steps over arrays: y is n x 3 (x, l, theta) row-major, u is n x 2. Stops at the first
 * fault (CS_FAULT; that step's row of u is {0, 0}). *done (may be NULL) = rows of u written,
 * the faulting step included. */
CS_API cs_status cs_step_many_d(cs_controller_d* ctl, const double* y, size_t n, double* u,
                                size_t* done);
/* One step tracking a user's reference sample instead of the planned move (the servo law of
 * docs/algorithm.md with that sample). CS_ERR_BUSY while a move runs; CS_ERR_MOVE if a value
 * is not finite (or does not fit its format, _q), phase is not a cs_phase or swing_damping
 * not 0/1 (nothing changes then). Afterwards the planned reference holds the sample's state
 * advanced by the step, so cs_start_move_* plans from there. */
CS_API cs_status cs_step_with_reference_d(cs_controller_d* ctl, const cs_reference_d* ref,
                                          double y_x, double y_l, double y_theta, double* u);

CS_API size_t cs_storage_size_f(void);
CS_API cs_status cs_init_f(void* storage, size_t size, const cs_config_f* config,
                           cs_controller_f** out);
CS_API cs_status cs_validate_f(const cs_config_f* config);
CS_API cs_status cs_reset_f(cs_controller_f* ctl, float x0, float l0);
CS_API cs_status cs_start_move_f(cs_controller_f* ctl, float x_target, float l_target,
                                 int zone);
CS_API cs_status cs_step_f(cs_controller_f* ctl, float y_x, float y_l, float y_theta,
                           float* u);
CS_API cs_status cs_signals_get_f(const cs_controller_f* ctl, cs_signals_f* out);
CS_API cs_status cs_step_many_f(cs_controller_f* ctl, const float* y, size_t n, float* u,
                                size_t* done);
CS_API cs_status cs_step_with_reference_f(cs_controller_f* ctl, const cs_reference_f* ref,
                                          float y_x, float y_l, float y_theta, float* u);

/* Fixed point (_q): crane_servo::ServoController<crane_servo::PaperFixed>, every quantity in
 * its own Q format (crane_servo/fixed_formats_paper.hpp), integer-only steps. The interface is
 * double: the configuration is converted at init (a value, or a coefficient derived from it,
 * that does not fit its format is CS_ERR_CONFIG naming it), measurements and targets at the
 * edge, signals back to double. A measurement outside its format is a fault, never a silent
 * saturation: x -> CS_FAULT_TRAVEL_POSITION, l -> CS_FAULT_ROPE_LENGTH, theta ->
 * CS_FAULT_SWING_ANGLE (NaN/inf -> CS_FAULT_NONFINITE). Reset positions and targets outside
 * the position format are CS_ERR_MOVE. */
typedef struct cs_controller_q cs_controller_q;
CS_API size_t cs_storage_size_q(void);
CS_API cs_status cs_init_q(void* storage, size_t size, const cs_config_d* config,
                           cs_controller_q** out);
CS_API cs_status cs_validate_q(const cs_config_d* config);
CS_API cs_status cs_reset_q(cs_controller_q* ctl, double x0, double l0);
CS_API cs_status cs_start_move_q(cs_controller_q* ctl, double x_target, double l_target,
                                 int zone);
CS_API cs_status cs_step_q(cs_controller_q* ctl, double y_x, double y_l, double y_theta,
                           double* u);
CS_API cs_status cs_signals_get_q(const cs_controller_q* ctl, cs_signals_d* out);
CS_API cs_status cs_step_many_q(cs_controller_q* ctl, const double* y, size_t n, double* u,
                                size_t* done);
CS_API cs_status cs_step_with_reference_q(cs_controller_q* ctl, const cs_reference_d* ref,
                                          double y_x, double y_l, double y_theta, double* u);
/* Saturation events of the fixed-point arithmetic since the last reset (process-wide, not
 * thread-safe; sticky at UINT32_MAX). 0 after a run means no intermediate saturated. */
CS_API uint32_t cs_fixed_saturations(void);
/* Set that count to 0. */
CS_API void cs_fixed_saturations_reset(void);

/* Batch step (src/crane_servo_c_batch.cpp): one cs_step_* per element over caller-owned
 * arrays, for N independent controllers stepped together (Monte Carlo sweeps). ctl[n] are
 * the handles, y is n x 3 (x, l, theta) row-major, u is n x 2 (written: element i's voltages,
 * {0, 0} unless its step returned CS_OK). status (may be NULL) gets each element's cs_status;
 * a NULL ctl[i] is CS_ERR_NULL for that element only. Every element is stepped whatever the
 * others return. Result: CS_OK if all were CS_OK, else the status of the first element that
 * was not, whose index goes to *first (may be NULL; n when all were CS_OK). CS_ERR_NULL and
 * *first = 0 if ctl, y or u is NULL (nothing stepped). Same results as n cs_step_* calls. */
CS_API cs_status cs_step_batch_d(cs_controller_d* const* ctl, const double* y, size_t n,
                                 double* u, int32_t* status, size_t* first);
CS_API cs_status cs_step_batch_f(cs_controller_f* const* ctl, const float* y, size_t n,
                                 float* u, int32_t* status, size_t* first);
CS_API cs_status cs_step_batch_q(cs_controller_q* const* ctl, const double* y, size_t n,
                                 double* u, int32_t* status, size_t* first);
/* cffi:end */

#ifdef __cplusplus
}
#endif

#endif /* CRANE_SERVO_H */

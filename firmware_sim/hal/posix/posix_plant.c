/*
 * The simulated crane behind `crane_servo_fw --sim` (posix_plant.h): each axis the discrete
 * model of the gains header (docs/algorithm.md: p += Ts v, v = a v + b u - bd fd) with the
 * load hanging straight (theta = 0): the disturbance is Coulomb friction and, on the rope, the
 * load's weight and inertia. Encoders: 4096 counts/rev, Table I pulleys (docs/paper_readings.md),
 * or the gains header's CRANE_SERVO_GAINS_ENCODER_* when it sets them. A test plant for the
 * loop's sequencing and faults, not the truth of the Python simulation.
 */
#define _POSIX_C_SOURCE 200809L
#include "posix_plant.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "crane_servo_gains.h"
#include "live_config.h"

#ifdef CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT
#define PLANT_RES_X CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT
#else
#define PLANT_RES_X (6.283185307179586 * 37.5e-3 / 4096.0)
#endif
#ifdef CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT
#define PLANT_RES_L CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT
#else
#define PLANT_RES_L (6.283185307179586 * 13.5e-3 / 4096.0)
#endif

static struct {
    double x, vx, l, vl;      /* state [m, m/s] */
    int32_t boot[3];          /* encoder counts at power-up */
    uint32_t ticks;           /* hal_wait_tick calls */
    uint32_t overrun_at;      /* 0 = never */
    uint32_t report_every;    /* 0 = no per-tick lines */
} s_plant = {(double)CRANE_SERVO_FW_HOME_X, 0.0, (double)CRANE_SERVO_FW_HOME_L, 0.0, {0, 0, 0}, 0u, 0u, 0u};

static double coulomb(const cs_axis_config_d* c, double v) {
    return v > 1e-6 ? c->alpha1 : (v < -1e-6 ? -c->alpha2 : 0.0);
}

static int parse_u32(const char* text, uint32_t* out) {
    char* end = NULL;
    const unsigned long v = strtoul(text, &end, 10);
    if (end == text || *end != '\0') {
        return -1;
    }
    *out = (uint32_t)v;
    return 0;
}

int posix_plant_init(int argc, char** argv) {
    for (int i = 0; i < argc; ++i) {
        const char* a = argv[i];
        int ok = 0;
        if (strncmp(a, "--boot-counts=", 14) == 0) {
            long v[3];
            ok = sscanf(a + 14, "%ld,%ld,%ld", &v[0], &v[1], &v[2]) == 3;
            for (int k = 0; ok && k < 3; ++k) {
                s_plant.boot[k] = (int32_t)v[k];
            }
        } else if (strncmp(a, "--overrun-at=", 13) == 0) {
            ok = parse_u32(a + 13, &s_plant.overrun_at) == 0;
        } else if (strncmp(a, "--report-every=", 15) == 0) {
            ok = parse_u32(a + 15, &s_plant.report_every) == 0;
        }
        if (!ok) {
            fprintf(stderr, "sim: bad option %s\n", a);
            return -1;
        }
    }
    return 0;
}

uint32_t posix_plant_tick(const float u[2]) {
    const cs_config_d* g = &crane_servo_gains_d;
    const cs_axis_config_d* t = &g->travel;
    const cs_axis_config_d* h = &g->hoist;
    /* Rope: fd = c m (dv/dt - g) + friction, dv/dt over the sample, solved for the new v. */
    const double cm = h->c * g->mass;
    const double vl = (h->a * s_plant.vl + h->b * u[1] -
                       h->bd * (cm * (-s_plant.vl / g->ts - g->gravity) + coulomb(h, s_plant.vl))) /
                      (1.0 + h->bd * cm / g->ts);
    s_plant.x += g->ts * s_plant.vx;
    s_plant.vx = t->a * s_plant.vx + t->b * u[0] - t->bd * coulomb(t, s_plant.vx);
    s_plant.l += g->ts * s_plant.vl;
    s_plant.vl = vl;
    ++s_plant.ticks;
    if (s_plant.report_every != 0u && s_plant.ticks % s_plant.report_every == 0u) {
        printf("sim tick=%u x_nm=%ld l_nm=%ld u_x_mV=%ld u_l_mV=%ld\n", (unsigned)s_plant.ticks,
               lround(s_plant.x * 1e9), lround(s_plant.l * 1e9), lround(u[0] * 1e3),
               lround(u[1] * 1e3));
    }
    return s_plant.ticks == s_plant.overrun_at ? 1u : 0u;
}

void posix_plant_encoders(int32_t counts[3]) {
    const double home_x = (double)CRANE_SERVO_FW_HOME_X, home_l = (double)CRANE_SERVO_FW_HOME_L;
    counts[0] = s_plant.boot[0] + (int32_t)lround((s_plant.x - home_x) / PLANT_RES_X);
    counts[1] = s_plant.boot[1] + (int32_t)lround((s_plant.l - home_l) / PLANT_RES_L);
    counts[2] = s_plant.boot[2]; /* the load hangs straight */
}

void posix_plant_report_end(const float u[2], uint32_t fault) {
    printf("sim end ticks=%u x_nm=%ld l_nm=%ld u_x_mV=%ld u_l_mV=%ld fault=%u\n",
           (unsigned)s_plant.ticks, lround(s_plant.x * 1e9), lround(s_plant.l * 1e9),
           lround(u[0] * 1e3), lround(u[1] * 1e3), (unsigned)fault);
    fflush(stdout);
}

/*
 * The replay (processor-in-the-loop) stream format: what the harness sends the firmware and
 * what the firmware sends back. All integers and floats little-endian, IEEE-754 binary32,
 * structures packed as written (every field is 4 bytes, so there is no padding); the Python
 * side (python/crane_servo/pil.py) reads and writes the same layout with numpy dtypes.
 *
 * Input file (measurements):
 *   cs_replay_in_header            32 bytes
 *   cs_replay_move   x n_moves     12 bytes each (n_moves <= CS_REPLAY_MAX_MOVES)
 *   cs_replay_sample x n_samples   12 bytes each: y_x [m], y_l [m], y_theta [rad]
 *
 * Semantics (the firmware and the host comparison do exactly this):
 *   reset(x0, l0); then for every sample k: if no move is active and moves remain, start the
 *   next move (x_target, l_target, hoist_zone) — refused moves are reported with status
 *   CS_ERR_MOVE in the record and skipped; then step(y_x, y_l, y_theta) and emit one output
 *   record. A fault latches (u = 0) as in docs/algorithm.md; the stream still goes on to the
 *   end so that the harness sees every sample.
 *
 * Output file (voltages):
 *   cs_replay_out_record x n_samples   12 bytes each
 *   cs_replay_out_trailer              64 bytes, at the end (the record count is only known
 *                                      at the end; a stream reader finds it by its magic)
 */
#ifndef CRANE_SERVO_FW_REPLAY_FORMAT_H
#define CRANE_SERVO_FW_REPLAY_FORMAT_H

#include <stdint.h>

#define CS_REPLAY_MAGIC_IN 0x49525343u      /* bytes "CSRI" */
#define CS_REPLAY_MAGIC_TRAILER 0x45525343u /* bytes "CSRE" */
#define CS_REPLAY_VERSION 1u
#define CS_REPLAY_MAX_MOVES 16u

typedef struct cs_replay_in_header {
    uint32_t magic;     /* CS_REPLAY_MAGIC_IN */
    uint32_t version;   /* CS_REPLAY_VERSION */
    uint32_t n_samples; /* measurement records after the move list */
    uint32_t n_moves;   /* move records after this header */
    float x0;           /* reset state: travel position [m] */
    float l0;           /* reset state: rope length [m] */
    uint32_t flags;     /* reserved, 0 */
    uint32_t reserved;  /* 0 */
} cs_replay_in_header;

typedef struct cs_replay_move {
    float x_target;      /* [m] */
    float l_target;      /* [m] */
    uint32_t hoist_zone; /* cs_hoist_zone: 0 accelerating, 1 decelerating */
} cs_replay_move;

typedef struct cs_replay_sample {
    float y[3]; /* y_x [m], y_l [m], y_theta [rad] */
} cs_replay_sample;

typedef struct cs_replay_out_record {
    float u[2];      /* applied voltages travel, hoist [V] (0 in the safe state) */
    uint8_t status;  /* cs_status of the step (CS_OK, CS_FAULT) or of a refused move */
    uint8_t faults;  /* CS_FAULT_* bits */
    uint8_t flags;   /* CS_FLAG_* bits */
    uint8_t phase;   /* cs_phase */
} cs_replay_out_record;

typedef struct cs_replay_out_trailer {
    uint32_t magic;             /* CS_REPLAY_MAGIC_TRAILER */
    uint32_t version;           /* CS_REPLAY_VERSION */
    uint32_t n_samples;         /* records written */
    uint32_t status;            /* 0 ok; otherwise the firmware's exit status */
    uint32_t first_fault;       /* sample index of the first fault, 0xFFFFFFFF if none */
    uint32_t steps_timed;       /* controller steps inside timed blocks */
    uint32_t step_ticks;        /* cycle-counter ticks spent in those steps */
    uint32_t max_block_ticks;   /* the slowest timed block */
    uint32_t max_block_steps;   /* ... and its number of steps */
    uint32_t cycle_hz;          /* cycle-counter frequency (SysTick clock) */
    uint32_t calib_instructions;/* instructions of the calibration block (nops) */
    uint32_t calib_ticks;       /* ticks they took (difference of two block lengths) */
    uint32_t insn_per_step_x100;/* steps' instructions per step x 100 (icount runs only) */
    char board[12];             /* hal_board_name(), NUL-padded */
} cs_replay_out_trailer;

#ifdef __cplusplus
static_assert(sizeof(cs_replay_in_header) == 32, "replay header layout");
static_assert(sizeof(cs_replay_move) == 12, "replay move layout");
static_assert(sizeof(cs_replay_sample) == 12, "replay sample layout");
static_assert(sizeof(cs_replay_out_record) == 12, "replay record layout");
static_assert(sizeof(cs_replay_out_trailer) == 64, "replay trailer layout");
#endif

#endif

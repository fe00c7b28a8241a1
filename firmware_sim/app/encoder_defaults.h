/* Encoder resolutions the firmware converts counts with. Optional in the gains header
 * (CRANE_SERVO_GAINS_ENCODER_*); the default is 4096 counts per revolution on the Table I
 * pulleys (docs/paper_readings.md). Include after crane_servo_gains.h. */
#ifndef CRANE_SERVO_FW_ENCODER_DEFAULTS_H
#define CRANE_SERVO_FW_ENCODER_DEFAULTS_H

#ifndef CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT
#define CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT (6.283185307179586 * 37.5e-3 / 4096.0)
#endif
#ifndef CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT
#define CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT (6.283185307179586 * 13.5e-3 / 4096.0)
#endif
#ifndef CRANE_SERVO_GAINS_ENCODER_THETA_RAD_PER_COUNT
#define CRANE_SERVO_GAINS_ENCODER_THETA_RAD_PER_COUNT (6.283185307179586 / 4096.0)
#endif

#endif /* CRANE_SERVO_FW_ENCODER_DEFAULTS_H */

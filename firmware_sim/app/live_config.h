/*
 * Settings of the live loop (app/live_loop.cpp) and the firmware-level fault bits, shared by
 * the application (C++) and the HALs (C). Every value can be overridden with -D.
 */
#ifndef CRANE_SERVO_FW_LIVE_CONFIG_H
#define CRANE_SERVO_FW_LIVE_CONFIG_H

/* Home positions [m]: where the crane stands at boot. The encoder counts read at boot are
 * their zero, so a measured position is home + (counts - counts at boot) * resolution. The
 * paper's trips start at x = 0.05 m, l = 0.25 m (docs/paper_readings.md). */
#ifndef CRANE_SERVO_FW_HOME_X
#define CRANE_SERVO_FW_HOME_X 0.05f
#endif
#ifndef CRANE_SERVO_FW_HOME_L
#define CRANE_SERVO_FW_HOME_L 0.25f
#endif

/* Ticks the default move table waits after each of its moves before the next one. */
#ifndef CRANE_SERVO_FW_DWELL_TICKS
#define CRANE_SERVO_FW_DWELL_TICKS 100u
#endif

/* Fault bits of the live loop (hal_set_fault, the "faults" of its log). The low byte holds the
 * controller's CS_FAULT_* bits when FW_FAULT_CONTROLLER is set. */
#define FW_FAULT_ENCODER 0x40u    /* hal_read_encoders failed */
#define FW_FAULT_BOOT 0x80u       /* configuration or reset refused, or no encoders at boot */
#define FW_FAULT_CONTROLLER 0x100u /* the controller faulted (measurement check) */
#define FW_FAULT_OVERRUN 0x200u   /* hal_wait_tick reported missed ticks */

#endif

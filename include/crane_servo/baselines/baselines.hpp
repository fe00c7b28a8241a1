// The baseline controllers the comparison runs beside the paper's (issue 12): input shaping of
// the travel reference (ZV, ZVD, fixed or following the rope), a discrete LQR of the trolley
// on the linearised travel + swing model, a cascaded PID per axis.
#ifndef CRANE_SERVO_BASELINES_BASELINES_HPP
#define CRANE_SERVO_BASELINES_BASELINES_HPP

#include "crane_servo/baselines/input_shaper.hpp"
#include "crane_servo/baselines/lqr_travel.hpp"
#include "crane_servo/baselines/pid_axis.hpp"
#include "crane_servo/baselines/shaped_profile.hpp"

#endif  // CRANE_SERVO_BASELINES_BASELINES_HPP

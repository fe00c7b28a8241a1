// Umbrella header of the crane_servo C++ library (header-only, C++17, no heap).
#ifndef CRANE_SERVO_SERVO_HPP
#define CRANE_SERVO_SERVO_HPP

#include "crane_servo/axes.hpp"
#include "crane_servo/config.hpp"
#include "crane_servo/disturbance.hpp"
#include "crane_servo/feedforward.hpp"
#include "crane_servo/fixed_formats_paper.hpp"
#include "crane_servo/fixed_point.hpp"
#include "crane_servo/lspb.hpp"
#include "crane_servo/move_sequencer.hpp"
#include "crane_servo/numerics.hpp"
#include "crane_servo/observer.hpp"
#include "crane_servo/reference_model.hpp"
#include "crane_servo/scalar_traits.hpp"
#include "crane_servo/servo_controller.hpp"
#include "crane_servo/signals.hpp"
#include "crane_servo/state_feedback.hpp"
#include "crane_servo/status.hpp"
#include "crane_servo/swing_damping.hpp"
#include "crane_servo/version.hpp"

#endif  // CRANE_SERVO_SERVO_HPP

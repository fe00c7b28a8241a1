// Outcome of the controller's run-time operations (reset, start_move, step). Configuration
// has its own, finer ConfigStatus (config.hpp).
#ifndef CRANE_SERVO_STATUS_HPP
#define CRANE_SERVO_STATUS_HPP

#include <cstdint>

namespace crane_servo {

enum class Status : std::uint8_t {
    kOk,
    kNotConfigured,    // configure() has not succeeded
    kNotReset,         // reset() has not been called since configure()
    kInitialState,     // reset() with a non-finite position
    kBusy,             // a move is still running
    kTargetNonFinite,  // start_move() target not finite
    kRopeTarget,       // start_move() rope target outside [rope_min, rope_max]
    kProfileTooLong,   // a trajectory does not fit in n_final samples
    kFault,            // measurement fault: 0 V, latched until reset
};

constexpr const char* message(Status status)
{
    switch (status) {
    case Status::kOk: return "";
    case Status::kNotConfigured: return "controller is not configured";
    case Status::kNotReset: return "controller must be reset before it can move or step";
    case Status::kInitialState: return "reset position (x0, l0) must be finite";
    case Status::kBusy: return "a move is still running";
    case Status::kTargetNonFinite: return "move target must be finite";
    case Status::kRopeTarget: return "rope length target must be within [rope_min, rope_max]";
    case Status::kProfileTooLong: return "move profile does not fit in n_final samples";
    case Status::kFault:
        return "measurement fault (non-finite value, rope length or swing angle out of range): "
               "0 V commanded, latched until reset";
    }
    return "unknown status";
}

}  // namespace crane_servo

#endif  // CRANE_SERVO_STATUS_HPP

// Library version. The single source of truth: CMakeLists.txt reads the numbers from here.
#ifndef CRANE_SERVO_VERSION_HPP
#define CRANE_SERVO_VERSION_HPP

#define CRANE_SERVO_VERSION_MAJOR 0
#define CRANE_SERVO_VERSION_MINOR 1
#define CRANE_SERVO_VERSION_PATCH 0
#define CRANE_SERVO_VERSION_STRING "0.1.0"

#endif  // CRANE_SERVO_VERSION_HPP

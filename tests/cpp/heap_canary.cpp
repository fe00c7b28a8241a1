// Deliberately allocates and throws: check_no_heap.cmake must reject this library, which shows
// that the check can fail at all (see tests/CMakeLists.txt).
#include <cstdlib>
#include <stdexcept>

void* crane_servo_canary_malloc(std::size_t n) { return std::malloc(n); }
int* crane_servo_canary_new() { return new int(1); }
void crane_servo_canary_throw() { throw std::runtime_error("canary"); }

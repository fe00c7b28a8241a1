# Toolchain file: Cortex-M0, no FPU (QEMU microbit).
set(ARM_CPU_FLAGS "-mcpu=cortex-m0 -mthumb -mfloat-abi=soft")
set(CRANE_SERVO_TARGET_CORE cortex-m0)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)

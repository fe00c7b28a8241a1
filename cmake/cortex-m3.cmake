# Toolchain file: Cortex-M3, no FPU (QEMU mps2-an385).
set(ARM_CPU_FLAGS "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft")
set(CRANE_SERVO_TARGET_CORE cortex-m3)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)

# Toolchain file: Cortex-M4F with single-precision FPU (QEMU mps2-an386).
set(ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CRANE_SERVO_TARGET_CORE cortex-m4f)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)

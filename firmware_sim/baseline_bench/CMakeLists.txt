# Instructions per step of the baseline controllers on a Cortex-M4F (QEMU mps2-an386), a
# bench ELF of its own beside the firmware (the firmware's startup, linker script and
# semihosting, not its HAL):
#   cmake -S firmware_sim/baseline_bench -B build/baseline-bench \
#         -DCMAKE_TOOLCHAIN_FILE=$PWD/cmake/cortex-m4f.cmake
#   cmake --build build/baseline-bench
#   qemu-system-arm -M mps2-an386 -nographic -semihosting-config enable=on,target=native \
#         -icount shift=0 -kernel build/baseline-bench/baseline_bench.elf
cmake_minimum_required(VERSION 3.16)
project(crane_servo_baseline_bench LANGUAGES C CXX)
set(CMAKE_C_STANDARD 11)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
if(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "the baseline bench is a Cortex-M image: give -DCMAKE_TOOLCHAIN_FILE="
                      "cmake/cortex-m4f.cmake")
endif()

set(_root "${CMAKE_CURRENT_SOURCE_DIR}/../..")
set(_cm_dir "${_root}/firmware_sim/platform/cortex_m")
find_path(EIGEN3_INCLUDE_DIR Eigen/Core HINTS /usr/include/eigen3 /usr/local/include/eigen3
          PATH_SUFFIXES eigen3 NO_CMAKE_FIND_ROOT_PATH)
if(NOT EIGEN3_INCLUDE_DIR)
  message(FATAL_ERROR "Eigen 3 not found (set EIGEN3_INCLUDE_DIR)")
endif()

add_executable(baseline_bench bench.cpp ${_cm_dir}/startup.c ${_cm_dir}/semihosting.c)
set_target_properties(baseline_bench PROPERTIES SUFFIX ".elf")
target_include_directories(baseline_bench PRIVATE ${_cm_dir} "${_root}/firmware_sim/config")
target_include_directories(baseline_bench SYSTEM PRIVATE "${_root}/include" "${EIGEN3_INCLUDE_DIR}")
# the firmware's flags: -O2, no fused multiply-add, no exceptions/RTTI, no heap
target_compile_options(baseline_bench PRIVATE -Wall -Wextra -O2 -ffp-contract=off
                       $<$<COMPILE_LANGUAGE:CXX>:-Wpedantic -Werror -fno-exceptions -fno-rtti
                       -fno-threadsafe-statics -fno-use-cxa-atexit>)
target_compile_definitions(baseline_bench PRIVATE NDEBUG EIGEN_NO_DEBUG EIGEN_NO_MALLOC
                           CRANE_SERVO_BARE_METAL)
target_link_options(baseline_bench PRIVATE -nostartfiles --specs=nano.specs -L${_cm_dir}
                    -T${_cm_dir}/mps2-an386.ld -Wl,--gc-sections)

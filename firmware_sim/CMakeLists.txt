# crane_servo firmware: one application, a HAL per board, host (POSIX) and Cortex-M builds.
#
#   host:   cmake -S firmware_sim -B build/fw-posix
#   M4F:    cmake -S firmware_sim -B build/fw-an386 -DCMAKE_TOOLCHAIN_FILE=cmake/cortex-m4f.cmake
#   M3:     cmake -S firmware_sim -B build/fw-an385 -DCMAKE_TOOLCHAIN_FILE=cmake/cortex-m3.cmake
#   M0:     cmake -S firmware_sim -B build/fw-microbit -DCMAKE_TOOLCHAIN_FILE=cmake/cortex-m0.cmake
# Options: CRANE_SERVO_BOARD (posix | mps2-an386 | mps2-an385 | microbit, default from the
# toolchain's core), CRANE_SERVO_SCALAR (float | fixed | double(host only)),
# CRANE_SERVO_GAINS_HEADER (the generated gains header; default: config/crane_servo_gains.h,
# the paper's design as `crane-servo design` writes it).
cmake_minimum_required(VERSION 3.20)
project(crane_servo_fw LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ---- options ---------------------------------------------------------------------------
if(CMAKE_CROSSCOMPILING)
  if(CRANE_SERVO_TARGET_CORE STREQUAL "cortex-m4f")
    set(_default_board mps2-an386)
  elseif(CRANE_SERVO_TARGET_CORE STREQUAL "cortex-m3")
    set(_default_board mps2-an385)
  elseif(CRANE_SERVO_TARGET_CORE STREQUAL "cortex-m0")
    set(_default_board microbit)
  else()
    set(_default_board mps2-an386)
  endif()
else()
  set(_default_board posix)
endif()
set(CRANE_SERVO_BOARD "${_default_board}" CACHE STRING "posix | mps2-an386 | mps2-an385 | microbit")
set_property(CACHE CRANE_SERVO_BOARD PROPERTY STRINGS posix mps2-an386 mps2-an385 microbit)
set(CRANE_SERVO_SCALAR "float" CACHE STRING "Scalar of the controller in the image: float | fixed | double")
set_property(CACHE CRANE_SERVO_SCALAR PROPERTY STRINGS float fixed double)
set(CRANE_SERVO_FIXED_TYPE "" CACHE STRING
    "C++ scalar for CRANE_SERVO_SCALAR=fixed (empty: crane_servo::PaperFixed, the per-quantity fixed-point controller)")
set(CRANE_SERVO_GAINS_HEADER "" CACHE FILEPATH
    "Generated gains header (crane_servo_gains.h); empty: stand-in from the paper's gains")
set(CRANE_SERVO_INCLUDE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../include" CACHE PATH
    "Directory holding crane_servo/*.hpp")
set(CRANE_SERVO_FW_LIVE_TICKS 0 CACHE STRING "Live mode: stop after N ticks (0 = run until a fault)")
set(CRANE_SERVO_FW_DWELL_TICKS 100 CACHE STRING "Live mode: ticks between the moves of the move table")
option(CRANE_SERVO_FW_ENHANCED "Build the controller's enhanced mode in (off: the paper's law only, less flash and RAM)" OFF)
option(CRANE_SERVO_FW_HIL_ALWAYS "Cortex-M: HIL mode at boot without the semihosting argument --hil (a board without a debugger)" OFF)

if(CRANE_SERVO_BOARD STREQUAL "posix")
  if(CMAKE_CROSSCOMPILING)
    message(FATAL_ERROR "CRANE_SERVO_BOARD=posix is the host build: configure without a toolchain file")
  endif()
elseif(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "CRANE_SERVO_BOARD=${CRANE_SERVO_BOARD} needs a Cortex-M toolchain file "
                      "(-DCMAKE_TOOLCHAIN_FILE=../cmake/cortex-m*.cmake)")
endif()
if(CRANE_SERVO_SCALAR STREQUAL "double" AND CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "CRANE_SERVO_SCALAR=double is for host builds only")
endif()
if(NOT CRANE_SERVO_SCALAR MATCHES "^(float|fixed|double)$")
  message(FATAL_ERROR "CRANE_SERVO_SCALAR must be float, fixed or double")
endif()

# ---- dependencies: the controller headers and Eigen (header-only) ----------------------
if(NOT EXISTS "${CRANE_SERVO_INCLUDE_DIR}/crane_servo/servo_controller.hpp")
  message(FATAL_ERROR "crane_servo/servo_controller.hpp not found under ${CRANE_SERVO_INCLUDE_DIR}")
endif()
find_path(EIGEN3_INCLUDE_DIR Eigen/Core
          HINTS /usr/include/eigen3 /usr/local/include/eigen3
          PATH_SUFFIXES eigen3 NO_CMAKE_FIND_ROOT_PATH)
if(NOT EIGEN3_INCLUDE_DIR)
  message(FATAL_ERROR "Eigen 3 not found (set EIGEN3_INCLUDE_DIR)")
endif()

# ---- gains header ----------------------------------------------------------------------
set(_gains_dir "${CMAKE_CURRENT_BINARY_DIR}/gains")
if(NOT CRANE_SERVO_GAINS_HEADER)
  # The paper's design with its gains.json; a pytest test keeps it within the design's
  # rounding of what crane_servo.design.codegen generates today.
  set(CRANE_SERVO_GAINS_HEADER "${CMAKE_CURRENT_SOURCE_DIR}/config/crane_servo_gains.h")
endif()
get_filename_component(_gains_src "${CRANE_SERVO_GAINS_HEADER}" ABSOLUTE)
if(NOT EXISTS "${_gains_src}")
  message(FATAL_ERROR "CRANE_SERVO_GAINS_HEADER=${_gains_src} does not exist")
endif()
# Copied under the fixed name the application includes; re-copied when it changes. The
# configuration it holds (gains.json beside the header, as crane_servo's harness writes it)
# goes beside the image: what a harness compares the image with is the image's own.
get_filename_component(_gains_src_dir "${_gains_src}" DIRECTORY)
set(_gains_outputs "${_gains_dir}/crane_servo_gains.h")
set(_gains_copies COMMAND ${CMAKE_COMMAND} -E copy "${_gains_src}" "${_gains_dir}/crane_servo_gains.h")
set(_gains_depends "${_gains_src}")
if(EXISTS "${_gains_src_dir}/gains.json")
  list(APPEND _gains_outputs "${CMAKE_CURRENT_BINARY_DIR}/gains.json")
  list(APPEND _gains_copies COMMAND ${CMAKE_COMMAND} -E copy "${_gains_src_dir}/gains.json"
       "${CMAKE_CURRENT_BINARY_DIR}/gains.json")
  list(APPEND _gains_depends "${_gains_src_dir}/gains.json")
endif()
add_custom_command(OUTPUT ${_gains_outputs}
                   COMMAND ${CMAKE_COMMAND} -E make_directory "${_gains_dir}"
                   ${_gains_copies}
                   DEPENDS ${_gains_depends} COMMENT "crane_servo_gains.h from ${_gains_src}")
add_custom_target(crane_servo_gains ALL DEPENDS ${_gains_outputs})

# ---- common compile settings -----------------------------------------------------------
string(TOUPPER "${CRANE_SERVO_SCALAR}" _scalar_uc)
set(_fw_defs CRANE_SERVO_FW_SCALAR_${_scalar_uc} EIGEN_NO_DEBUG EIGEN_NO_MALLOC
    EIGEN_DONT_VECTORIZE NDEBUG CRANE_SERVO_FW_LIVE_TICKS=${CRANE_SERVO_FW_LIVE_TICKS}
    CRANE_SERVO_FW_DWELL_TICKS=${CRANE_SERVO_FW_DWELL_TICKS}u)
if(NOT CRANE_SERVO_FW_ENHANCED)
  list(APPEND _fw_defs CRANE_SERVO_ENHANCED_MODE=0)
endif()
if(CRANE_SERVO_FW_HIL_ALWAYS)
  list(APPEND _fw_defs CRANE_SERVO_FW_HIL_ALWAYS=1 CRANE_SERVO_FW_HIL_LOG=0)
endif()
if(CRANE_SERVO_FIXED_TYPE)
  list(APPEND _fw_defs "CRANE_SERVO_FW_FIXED_TYPE=${CRANE_SERVO_FIXED_TYPE}")
endif()
set(CRANE_SERVO_FW_OPT "-O2" CACHE STRING "Optimisation flag of the firmware sources")
# -ffp-contract=off: no fused multiply-add, so an image computes what the host library computes.
set(_fw_opts -Wall -Wextra ${CRANE_SERVO_FW_OPT} -ffp-contract=off)
if(CMAKE_CROSSCOMPILING)
  list(APPEND _fw_opts $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti -fno-threadsafe-statics
       -fno-use-cxa-atexit> -ffunction-sections -fdata-sections)
endif()
string(REPLACE "-" "_" _board_id "${CRANE_SERVO_BOARD}")

# The controller alone (sized on its own).
add_library(crane_servo_ctl STATIC app/controller_port.cpp)
add_dependencies(crane_servo_ctl crane_servo_gains)
target_include_directories(crane_servo_ctl PUBLIC app PRIVATE "${_gains_dir}")
target_include_directories(crane_servo_ctl SYSTEM PUBLIC "${CRANE_SERVO_INCLUDE_DIR}" "${EIGEN3_INCLUDE_DIR}")
target_compile_definitions(crane_servo_ctl PUBLIC ${_fw_defs})
target_compile_options(crane_servo_ctl PRIVATE ${_fw_opts})

set(_app_src app/main.cpp app/live_loop.cpp app/move_table.cpp app/fmt.c
    app/hil_loop.cpp app/hil_session.cpp)
if(CRANE_SERVO_BOARD STREQUAL "posix")
  # posix_plant.c: the simulated crane of `crane_servo_fw --sim` (live loop tests);
  # hal_link_posix.c: the HIL link (`--hil`, a pty or stdin/stdout).
  set(_hal_src hal/posix/hal_posix.c hal/posix/posix_plant.c hal/posix/hal_link_posix.c)
else()
  set(_cm_dir "${CMAKE_CURRENT_SOURCE_DIR}/platform/cortex_m")
  set(_hal_src hal/cortex_m/hal_cortex_m.c platform/cortex_m/semihosting.c platform/cortex_m/startup.c)
  if(CRANE_SERVO_BOARD MATCHES "^mps2-")
    list(APPEND _hal_src hal/mps2/hal_mps2.c)
  elseif(CRANE_SERVO_BOARD STREQUAL "microbit")
    list(APPEND _hal_src hal/microbit/hal_microbit.c)
  else()
    message(FATAL_ERROR "unknown CRANE_SERVO_BOARD ${CRANE_SERVO_BOARD}")
  endif()
  set(_ld "${_cm_dir}/${CRANE_SERVO_BOARD}.ld")
  # No start files, no heap: newlib-nano only for memcpy/memset/libm; nothing provides _sbrk,
  # so an accidental malloc fails the link.
  set(_bare_link -nostartfiles --specs=nano.specs -L${_cm_dir} -T${_ld} -Wl,--gc-sections
      -Wl,-Map=$<TARGET_FILE:crane_servo_fw>.map -Wl,--print-memory-usage)
endif()

function(crane_servo_fw_executable name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE app hal hal/cortex_m platform/cortex_m)
  target_compile_definitions(${name} PRIVATE CRANE_SERVO_BOARD_NAME="${CRANE_SERVO_BOARD}")
  target_compile_options(${name} PRIVATE ${_fw_opts})
  if(CMAKE_CROSSCOMPILING)
    set_target_properties(${name} PROPERTIES SUFFIX ".elf" LINK_DEPENDS "${_ld};${_cm_dir}/cortex_m_sections.ld")
    string(REPLACE "$<TARGET_FILE:crane_servo_fw>" "$<TARGET_FILE:${name}>" _link "${_bare_link}")
    target_link_options(${name} PRIVATE ${_link})
  endif()
endfunction()

crane_servo_fw_executable(crane_servo_fw ${_app_src} ${_hal_src})
target_link_libraries(crane_servo_fw PRIVATE crane_servo_ctl)
# The simulated plant (POSIX) and the HIL hello (config hash) take the gains header.
target_include_directories(crane_servo_fw PRIVATE "${_gains_dir}")
add_dependencies(crane_servo_fw crane_servo_gains)
if(NOT CMAKE_CROSSCOMPILING)
  target_link_libraries(crane_servo_fw PRIVATE m)
endif()

if(NOT CMAKE_CROSSCOMPILING)
  # Host tests of the HIL mode: the link watchdog alone, and a scripted host (tests/hil_peer)
  # driving `crane_servo_fw --hil` over pipes and over a pty.
  enable_testing()
  add_executable(test_link_watchdog tests/test_link_watchdog.cpp)
  target_include_directories(test_link_watchdog PRIVATE app)
  target_compile_options(test_link_watchdog PRIVATE ${_fw_opts} -Wpedantic -Werror)
  add_executable(test_seq_order tests/test_seq_order.cpp)
  target_include_directories(test_seq_order PRIVATE app)
  target_compile_options(test_seq_order PRIVATE ${_fw_opts} -Wpedantic -Werror)
  add_executable(hil_peer tests/hil_peer.cpp)
  target_link_libraries(hil_peer PRIVATE crane_servo_ctl)
  target_include_directories(hil_peer PRIVATE app "${_gains_dir}")
  target_compile_options(hil_peer PRIVATE ${_fw_opts})
  # Misuse of the replay mode (bad headers, moves, samples, missing files, write errors).
  add_executable(replay_misuse tests/replay_misuse.cpp)
  target_include_directories(replay_misuse PRIVATE app "${CRANE_SERVO_INCLUDE_DIR}")
  target_compile_options(replay_misuse PRIVATE ${_fw_opts})
  add_test(NAME fw_replay_misuse
           COMMAND replay_misuse $<TARGET_FILE:crane_servo_fw> ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fw_replay_misuse PROPERTIES TIMEOUT 60)
  add_test(NAME fw_link_watchdog COMMAND test_link_watchdog)
  add_test(NAME fw_seq_order COMMAND test_seq_order)
  foreach(_link stdio pty)
    add_test(NAME fw_hil_${_link} COMMAND hil_peer $<TARGET_FILE:crane_servo_fw> ${_link})
    set_tests_properties(fw_hil_${_link} PROPERTIES TIMEOUT 60)
  endforeach()
endif()

if(CMAKE_CROSSCOMPILING)
  # Size of the controller as linked (with the libm/libgcc code it pulls): the same startup
  # and HAL with a main that only configures and steps, minus the image without controller.
  crane_servo_fw_executable(crane_servo_ctl_only tools/size_ctl_only.cpp ${_hal_src})
  target_link_libraries(crane_servo_ctl_only PRIVATE crane_servo_ctl)
  target_compile_definitions(crane_servo_ctl_only PRIVATE CRANE_SERVO_FW_WITH_CONTROLLER=1)
  crane_servo_fw_executable(crane_servo_no_ctl tools/size_ctl_only.cpp ${_hal_src})
  target_compile_definitions(crane_servo_no_ctl PRIVATE CRANE_SERVO_FW_WITH_CONTROLLER=0)
  target_include_directories(crane_servo_no_ctl SYSTEM PRIVATE "${CRANE_SERVO_INCLUDE_DIR}" "${EIGEN3_INCLUDE_DIR}")
  target_compile_definitions(crane_servo_no_ctl PRIVATE ${_fw_defs})

  # The application without the HIL mode (CRANE_SERVO_FW_HIL=0): the difference of the two
  # images is the link code (session, protocol, HAL link), printed by fw_size.
  list(REMOVE_ITEM _app_src app/hil_loop.cpp app/hil_session.cpp)
  crane_servo_fw_executable(crane_servo_fw_nohil ${_app_src} ${_hal_src})
  target_link_libraries(crane_servo_fw_nohil PRIVATE crane_servo_ctl)
  target_compile_definitions(crane_servo_fw_nohil PRIVATE CRANE_SERVO_FW_HIL=0)
  target_include_directories(crane_servo_fw_nohil PRIVATE "${_gains_dir}")

  find_program(ARM_SIZE NAMES arm-none-eabi-size)
  find_program(ARM_NM NAMES arm-none-eabi-nm)
  if(NOT ARM_SIZE OR NOT ARM_NM)
    message(FATAL_ERROR "arm-none-eabi-size and arm-none-eabi-nm are needed (binutils-arm-none-eabi)")
  endif()
  add_custom_target(fw_size ALL
    COMMAND ${ARM_SIZE} -B $<TARGET_FILE:crane_servo_fw> $<TARGET_FILE:crane_servo_ctl_only>
            $<TARGET_FILE:crane_servo_no_ctl> $<TARGET_FILE:crane_servo_ctl>
            $<TARGET_FILE:crane_servo_fw_nohil>
    COMMAND ${CMAKE_COMMAND} -DSIZE=${ARM_SIZE} -DWITH=$<TARGET_FILE:crane_servo_fw>
            -DWITHOUT=$<TARGET_FILE:crane_servo_fw_nohil> -P ${CMAKE_CURRENT_SOURCE_DIR}/tools/link_size.cmake
    DEPENDS crane_servo_fw crane_servo_ctl_only crane_servo_no_ctl crane_servo_ctl
            crane_servo_fw_nohil
    COMMENT "arm-none-eabi-size of the images and of the controller library")

  # ctest: no heap / no exception support in the images (the project's nm check).
  enable_testing()
  set(_nm_check "${CMAKE_CURRENT_SOURCE_DIR}/../cmake/check_no_heap.cmake")
  foreach(_t crane_servo_fw crane_servo_ctl_only)
    add_test(NAME fw_no_heap_${_t}
             COMMAND ${CMAKE_COMMAND} -DFILE=$<TARGET_FILE:${_t}> -DNM=${ARM_NM} -DREQUIRE=main
                     -P "${_nm_check}")
  endforeach()
endif()

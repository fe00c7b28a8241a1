cmake_minimum_required(VERSION 3.16)

# The version lives in one place, include/crane_servo/version.hpp.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/include/crane_servo/version.hpp" _crane_servo_version
     REGEX "^#define CRANE_SERVO_VERSION_STRING ")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" _crane_servo_version "${_crane_servo_version}")

project(crane_servo
        VERSION ${_crane_servo_version}
        DESCRIPTION "Discrete-time servo controller for overhead cranes"
        LANGUAGES C CXX)

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(_crane_servo_top_level ON)
else()
  set(_crane_servo_top_level OFF)
endif()

# A project that adds crane_servo with add_subdirectory() gets the libraries only: no tests,
# no demo firmware, and its own build type.
option(CRANE_SERVO_BUILD_TESTS "Build the C++ unit tests" ${_crane_servo_top_level})
option(CRANE_SERVO_BUILD_FIRMWARE
       "Build the demo firmware (firmware_sim/) with a Cortex-M toolchain" ${_crane_servo_top_level})
option(CRANE_SERVO_PYTHON "Build the shared library for the Python wheel (scikit-build-core)" OFF)

# Release unless told otherwise (single-config generators; multi-config ones choose per build).
if(_crane_servo_top_level AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  set_property(CACHE CMAKE_BUILD_TYPE PROPERTY STRINGS Debug Release MinSizeRel RelWithDebInfo)
endif()

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# Bare-metal toolchains (cmake/cortex-*.cmake) set CMAKE_SYSTEM_NAME to Generic.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set(CRANE_SERVO_BARE_METAL ON)
else()
  set(CRANE_SERVO_BARE_METAL OFF)
endif()

# libm: the C ABI calls cos, sin and sqrt. A C++ link brings libm with libstdc++, a C link
# does not, so the C ABI libraries carry it (exported as $<LINK_ONLY:m> by the static one).
# Bare metal: newlib's libm.
if(CRANE_SERVO_BARE_METAL)
  set(CRANE_SERVO_LIBM m)
else()
  include(CheckLibraryExists)
  check_library_exists(m cos "" CRANE_SERVO_HAVE_LIBM)
  set(CRANE_SERVO_LIBM "")
  if(CRANE_SERVO_HAVE_LIBM)
    set(CRANE_SERVO_LIBM m)
  endif()
endif()

# Flags of every target this project compiles (not imposed on consumers of the headers).
function(crane_servo_strict target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF C_EXTENSIONS OFF)
endfunction()

# ---- Header-only controller ----------------------------------------------------------------
add_library(crane_servo_servo INTERFACE)
add_library(crane_servo::servo ALIAS crane_servo_servo)
set_target_properties(crane_servo_servo PROPERTIES EXPORT_NAME servo)
target_include_directories(crane_servo_servo INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(crane_servo_servo INTERFACE cxx_std_17)
target_link_libraries(crane_servo_servo INTERFACE Eigen3::Eigen)

# ---- C ABI (src/) ----------------------------------------------------------------------------
# One source, built as a shared library (Python harness) and a static one (firmware, C/C++
# programs). No exceptions or RTTI: nothing can be thrown across the ABI.
function(crane_servo_add_c_api target type)
  add_library(${target} ${type} ${PROJECT_SOURCE_DIR}/src/crane_servo_c_api.cpp
              ${PROJECT_SOURCE_DIR}/src/crane_servo_c_batch.cpp
              ${PROJECT_SOURCE_DIR}/src/crane_servo_c_baselines.cpp)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # The headers (and Eigen) are needed to build it, not to use it: a C program that links the
  # installed library needs neither Eigen nor the C++ target.
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:crane_servo_servo> ${CRANE_SERVO_LIBM})
  target_compile_options(${target} PRIVATE -fno-exceptions -fno-rtti)
  if(CRANE_SERVO_BARE_METAL)
    # No assert in any build type: __assert_func brings fprintf, stdio and malloc into the
    # image (a Debug or untyped build of a user's project would otherwise need a heap).
    target_compile_definitions(${target} PRIVATE CRANE_SERVO_BARE_METAL NDEBUG EIGEN_NO_DEBUG
                               EIGEN_NO_MALLOC)
  else()
    # The double build must match the Python twin to 1e-9 V: no fused multiply-add.
    target_compile_options(${target} PRIVATE -ffp-contract=off)
  endif()
  set_target_properties(${target} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  crane_servo_strict(${target})
endfunction()

crane_servo_add_c_api(crane_servo_static STATIC)
add_library(crane_servo::crane_servo_static ALIAS crane_servo_static)
set_target_properties(crane_servo_static PROPERTIES
  OUTPUT_NAME crane_servo_static
  EXPORT_NAME crane_servo_static)
if(NOT CRANE_SERVO_BARE_METAL)
  set_target_properties(crane_servo_static PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

set(_crane_servo_installed_targets crane_servo_static)
if(NOT CMAKE_CROSSCOMPILING)
  crane_servo_add_c_api(crane_servo SHARED)
  add_library(crane_servo::crane_servo ALIAS crane_servo)
  target_compile_definitions(crane_servo PRIVATE CRANE_SERVO_BUILDING_SHARED)
  set_target_properties(crane_servo PROPERTIES OUTPUT_NAME crane_servo EXPORT_NAME crane_servo)
  if(NOT CRANE_SERVO_PYTHON)
    # A wheel cannot hold symlinks, so the Python build ships a plain libcrane_servo.so.
    set_target_properties(crane_servo PROPERTIES
      VERSION ${PROJECT_VERSION}
      SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  endif()
  list(APPEND _crane_servo_installed_targets crane_servo)

  # The compiled batched plant + closed loop of the sweeps (src/sim/, crane_servo_sim.h):
  # host only, loaded by crane_servo.sim.batch next to libcrane_servo. -ffp-contract=off:
  # bit-identical to the Python plant (python/crane_servo/sim).
  add_library(crane_servo_sim SHARED ${PROJECT_SOURCE_DIR}/src/sim/crane_servo_sim.cpp)
  target_include_directories(crane_servo_sim PRIVATE ${PROJECT_SOURCE_DIR}/src/sim)
  target_link_libraries(crane_servo_sim PRIVATE crane_servo ${CRANE_SERVO_LIBM})
  target_compile_options(crane_servo_sim PRIVATE -fno-exceptions -fno-rtti -ffp-contract=off)
  set_target_properties(crane_servo_sim PROPERTIES
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    BUILD_RPATH "$ORIGIN" INSTALL_RPATH "$ORIGIN")
  crane_servo_strict(crane_servo_sim)
endif()

# ---- Install ---------------------------------------------------------------------------------
if(CRANE_SERVO_PYTHON)
  # scikit-build-core: the library and its C header go into the wheel, nothing else.
  install(TARGETS crane_servo crane_servo_sim
          LIBRARY DESTINATION crane_servo/_lib
          RUNTIME DESTINATION crane_servo/_lib)
  install(FILES ${PROJECT_SOURCE_DIR}/src/sim/crane_servo_sim.h
          DESTINATION crane_servo/_lib/include/crane_servo)
  # The C header (cffi reads its declarations) and the fixed-point formats (the HIL harness
  # converts counts as the fixed-point images do).
  install(FILES ${PROJECT_SOURCE_DIR}/include/crane_servo/crane_servo.h
                ${PROJECT_SOURCE_DIR}/include/crane_servo/crane_servo_baselines.h
                ${PROJECT_SOURCE_DIR}/include/crane_servo/fixed_formats_paper.hpp
          DESTINATION crane_servo/_lib/include/crane_servo)
else()
  include(CMakePackageConfigHelpers)
  set(_crane_servo_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/crane_servo)

  # Two export sets: the C ABI (no dependency) and the header-only C++ target (Eigen), which
  # crane_servoConfig.cmake loads only when Eigen is there or the servo component is asked for.
  install(TARGETS ${_crane_servo_installed_targets}
          EXPORT crane_servoTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(TARGETS crane_servo_servo EXPORT crane_servoServoTargets)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")
  install(EXPORT crane_servoTargets
          NAMESPACE crane_servo::
          DESTINATION ${_crane_servo_cmake_dir})
  install(EXPORT crane_servoServoTargets
          NAMESPACE crane_servo::
          DESTINATION ${_crane_servo_cmake_dir})

  configure_package_config_file(
    ${PROJECT_SOURCE_DIR}/cmake/crane_servoConfig.cmake.in
    ${PROJECT_BINARY_DIR}/crane_servoConfig.cmake
    INSTALL_DESTINATION ${_crane_servo_cmake_dir})
  # 0.x: a minor release may break the API.
  write_basic_package_version_file(
    ${PROJECT_BINARY_DIR}/crane_servoConfigVersion.cmake
    VERSION ${PROJECT_VERSION}
    COMPATIBILITY SameMinorVersion)
  install(FILES
          ${PROJECT_BINARY_DIR}/crane_servoConfig.cmake
          ${PROJECT_BINARY_DIR}/crane_servoConfigVersion.cmake
          DESTINATION ${_crane_servo_cmake_dir})
endif()

# ---- Tests -----------------------------------------------------------------------------------
if(CRANE_SERVO_BUILD_TESTS AND NOT CMAKE_CROSSCOMPILING)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- Firmware hook ---------------------------------------------------------------------------
# firmware_sim/ (the demo Cortex-M firmware) joins a top-level build with an arm toolchain.
if(CRANE_SERVO_BUILD_FIRMWARE AND CMAKE_CROSSCOMPILING)
  add_subdirectory(firmware_sim)
endif()

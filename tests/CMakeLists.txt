# C++ unit tests, an ASan+UBSan twin of each, and the packaging / firmware checks.
find_package(GTest REQUIRED)
include(GoogleTest)

# -fsanitize=enum: an out-of-range value loaded as an enum type (issue 13 finding 5).
set(CRANE_SERVO_SANITIZERS -fsanitize=address,undefined,enum -fno-sanitize-recover=all
    -fno-omit-frame-pointer)

# The C ABI once more, sanitized, for the sanitized test executables.
add_library(crane_servo_c_api_asan STATIC ${PROJECT_SOURCE_DIR}/src/crane_servo_c_api.cpp
            ${PROJECT_SOURCE_DIR}/src/crane_servo_c_batch.cpp
            ${PROJECT_SOURCE_DIR}/src/crane_servo_c_baselines.cpp)
target_link_libraries(crane_servo_c_api_asan PUBLIC crane_servo_servo)
target_compile_options(crane_servo_c_api_asan PRIVATE -fno-exceptions -fno-rtti -ffp-contract=off
                       ${CRANE_SERVO_SANITIZERS})
target_link_options(crane_servo_c_api_asan PUBLIC ${CRANE_SERVO_SANITIZERS})
crane_servo_strict(crane_servo_c_api_asan)

# Every tests/cpp/test_*.cpp is its own executable (new files are picked up at the next build).
file(GLOB CRANE_SERVO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/test_*.cpp)
foreach(source IN LISTS CRANE_SERVO_TEST_SOURCES)
  get_filename_component(name ${source} NAME_WE)

  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
  target_link_libraries(${name} PRIVATE crane_servo::servo crane_servo::crane_servo
                        GTest::gtest_main)
  crane_servo_strict(${name})
  gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60)

  add_executable(${name}_asan ${source})
  target_include_directories(${name}_asan PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
  target_compile_options(${name}_asan PRIVATE ${CRANE_SERVO_SANITIZERS})
  target_link_libraries(${name}_asan PRIVATE crane_servo_c_api_asan GTest::gtest_main)
  crane_servo_strict(${name}_asan)
  gtest_discover_tests(${name}_asan TEST_PREFIX "asan.${name}." DISCOVERY_TIMEOUT 60)
endforeach()

# The C header must stay plain C (cffi reads it too).
add_library(crane_servo_c_header_check OBJECT cpp/c_header_check.c)
target_include_directories(crane_servo_c_header_check PRIVATE ${PROJECT_SOURCE_DIR}/include)
set_target_properties(crane_servo_c_header_check PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
crane_servo_strict(crane_servo_c_header_check)

# ---- No heap, no exceptions ------------------------------------------------------------------
set(CRANE_SERVO_CHECK_NO_HEAP ${PROJECT_SOURCE_DIR}/cmake/check_no_heap.cmake)
set(CRANE_SERVO_ABI_SYMBOLS "cs_step_d;cs_step_f;cs_init_d;cs_init_f")

add_test(NAME check_no_heap.host_static
         COMMAND ${CMAKE_COMMAND} -DFILE=$<TARGET_FILE:crane_servo_static> -DNM=${CMAKE_NM}
                 "-DREQUIRE=${CRANE_SERVO_ABI_SYMBOLS}" -P ${CRANE_SERVO_CHECK_NO_HEAP})

# Proof that the check is not vacuous: it must reject a library that allocates and throws.
add_library(crane_servo_heap_canary STATIC cpp/heap_canary.cpp)
add_test(NAME check_no_heap.rejects_heap_canary
         COMMAND ${CMAKE_COMMAND} -DFILE=$<TARGET_FILE:crane_servo_heap_canary> -DNM=${CMAKE_NM}
                 -P ${CRANE_SERVO_CHECK_NO_HEAP})
set_tests_properties(check_no_heap.rejects_heap_canary PROPERTIES
  PASS_REGULAR_EXPRESSION "heap or exception support referenced.*_Znw.*__cxa_throw.*malloc")

# ---- Cortex-M4F cross build ------------------------------------------------------------------
# The cross tools are part of the test suite: missing under CI (CI=true) is a configure error,
# elsewhere a test that fails and says what to install (scripts/install_system_packages.sh).
find_program(CRANE_SERVO_ARM_GCC arm-none-eabi-gcc)
find_program(CRANE_SERVO_ARM_GXX arm-none-eabi-g++)
find_program(CRANE_SERVO_ARM_NM arm-none-eabi-nm)
find_program(CRANE_SERVO_ARM_SIZE arm-none-eabi-size)
set(_arm_missing "")
foreach(_tool GCC GXX NM SIZE)
  if(NOT CRANE_SERVO_ARM_${_tool})
    string(TOLOWER "${_tool}" _name)
    string(REPLACE "gxx" "g++" _name "${_name}")
    list(APPEND _arm_missing "arm-none-eabi-${_name}")
  endif()
endforeach()
if(_arm_missing)
  list(JOIN _arm_missing ", " _arm_missing_text)
  if("$ENV{CI}" STREQUAL "true")
    message(FATAL_ERROR "crane_servo: ${_arm_missing_text} not found: the cross-build tests "
                        "cannot run (scripts/install_system_packages.sh installs them)")
  endif()
  add_test(NAME cross.toolchain_present
           COMMAND ${CMAKE_COMMAND} -E echo "missing: ${_arm_missing_text} (cross-build tests not run)")
  set_tests_properties(cross.toolchain_present PROPERTIES WILL_FAIL ON)
endif()
if(NOT _arm_missing)
  set(_m4f_dir ${CMAKE_BINARY_DIR}/cortex-m4f)
  # The toolchain confines package search to the (empty) sysroot: point at the host Eigen.
  add_test(NAME cross.cortex-m4f.build
           COMMAND ${CMAKE_CTEST_COMMAND}
                   --build-and-test ${PROJECT_SOURCE_DIR} ${_m4f_dir}
                   --build-generator ${CMAKE_GENERATOR}
                   --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                   --build-target crane_servo_static
                   --build-noclean
                   --build-options
                     -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/cortex-m4f.cmake
                     -DCMAKE_BUILD_TYPE=MinSizeRel
                     -DEigen3_DIR=${Eigen3_DIR})
  set_tests_properties(cross.cortex-m4f.build PROPERTIES
    FIXTURES_SETUP cortex_m4f_build
    TIMEOUT 600)

  add_test(NAME cross.cortex-m4f.check_no_heap
           COMMAND ${CMAKE_COMMAND} -DFILE=${_m4f_dir}/libcrane_servo_static.a
                   -DNM=${CRANE_SERVO_ARM_NM} "-DREQUIRE=${CRANE_SERVO_ABI_SYMBOLS}"
                   -P ${CRANE_SERVO_CHECK_NO_HEAP})
  set_tests_properties(cross.cortex-m4f.check_no_heap PROPERTIES
    FIXTURES_REQUIRED cortex_m4f_build)

  # A user's bare-metal project: add_subdirectory(crane_servo) with the M4F toolchain, a small
  # C application on crane_servo::crane_servo_static, no firmware or tests brought in.
  set(_m4f_consumer ${CMAKE_BINARY_DIR}/consumers/m4f_add_subdirectory)
  add_test(NAME consumer.m4f_add_subdirectory.build
           COMMAND ${CMAKE_CTEST_COMMAND}
                   --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumers/m4f_add_subdirectory
                                    ${_m4f_consumer}
                   --build-generator ${CMAKE_GENERATOR}
                   --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                   --build-noclean
                   --build-options
                     -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/cortex-m4f.cmake
                     -DCRANE_SERVO_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                     -DCRANE_SERVO_GAINS_DIR=${PROJECT_SOURCE_DIR}/firmware_sim/config
                     -DEigen3_DIR=${Eigen3_DIR})
  set_tests_properties(consumer.m4f_add_subdirectory.build PROPERTIES
    FIXTURES_SETUP m4f_consumer
    TIMEOUT 600)
  add_test(NAME consumer.m4f_add_subdirectory.check_no_heap
           COMMAND ${CMAKE_COMMAND} -DFILE=${_m4f_consumer}/m4f_app.elf -DNM=${CRANE_SERVO_ARM_NM}
                   "-DREQUIRE=main;Reset_Handler;cs_init_f;cs_step_f" -P ${CRANE_SERVO_CHECK_NO_HEAP})
  set_tests_properties(consumer.m4f_add_subdirectory.check_no_heap PROPERTIES
    FIXTURES_REQUIRED m4f_consumer)
endif()

# ---- Firmware images (firmware_sim/): build each board, nm-check every ELF ---------------------
# One FIXTURES_SETUP test per image configures and builds firmware_sim with the board's
# toolchain file into <build>/firmware/<image>; then the project's nm check runs on the
# application and on the controller-only sizing image (no heap, no exception support; the
# REQUIREd symbols make sure the right files were checked). The QEMU processor-in-the-loop
# comparisons and the budget are in pytest (tests/python/test_firmware_pil.py) and
# `crane-servo budget`.
set(_fw_images
  # name            toolchain       board       scalar
  "an386-float|cortex-m4f|mps2-an386|float"
  "an385-fixed|cortex-m3|mps2-an385|fixed"
  "an385-float|cortex-m3|mps2-an385|float"
  "microbit-fixed|cortex-m0|microbit|fixed")
set(_fw_required "Reset_Handler;main;_ZN2fw9configureEv")
if(NOT _arm_missing)
  foreach(_img IN LISTS _fw_images)
    string(REPLACE "|" ";" _fields "${_img}")
    list(GET _fields 0 _name)
    list(GET _fields 1 _toolchain)
    list(GET _fields 2 _board)
    list(GET _fields 3 _scalar)
    set(_dir ${CMAKE_BINARY_DIR}/firmware/${_name})
    add_test(NAME firmware.${_name}.build
             COMMAND ${CMAKE_CTEST_COMMAND}
                     --build-and-test ${PROJECT_SOURCE_DIR}/firmware_sim ${_dir}
                     --build-generator ${CMAKE_GENERATOR}
                     --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                     --build-noclean
                     --build-options
                       -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/${_toolchain}.cmake
                       -DCRANE_SERVO_BOARD=${_board}
                       -DCRANE_SERVO_SCALAR=${_scalar})
    set_tests_properties(firmware.${_name}.build PROPERTIES
      FIXTURES_SETUP firmware_${_name}
      TIMEOUT 600)
    foreach(_elf crane_servo_fw crane_servo_ctl_only)
      add_test(NAME firmware.${_name}.check_no_heap.${_elf}
               COMMAND ${CMAKE_COMMAND} -DFILE=${_dir}/${_elf}.elf -DNM=${CRANE_SERVO_ARM_NM}
                       "-DREQUIRE=${_fw_required}" -P ${CRANE_SERVO_CHECK_NO_HEAP})
      set_tests_properties(firmware.${_name}.check_no_heap.${_elf} PROPERTIES
        FIXTURES_REQUIRED firmware_${_name})
    endforeach()
  endforeach()
endif()

# The POSIX host build of the same application; its live loop runs on the simulated crane
# (`crane_servo_fw --sim`, virtual time) for the four trips of the move table and stops:
# 4 x (1400-sample trip + dwell) ticks.
set(_fw_dwell 100)
math(EXPR _fw_live_ticks "4 * (1400 + ${_fw_dwell})")
set(_posix_fw ${CMAKE_BINARY_DIR}/firmware/posix-float)
add_test(NAME firmware.posix-float.build
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${PROJECT_SOURCE_DIR}/firmware_sim ${_posix_fw}
                 --build-generator ${CMAKE_GENERATOR}
                 --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                 --build-noclean
                 --build-options
                   -DCRANE_SERVO_BOARD=posix -DCRANE_SERVO_SCALAR=float
                   -DCRANE_SERVO_FW_LIVE_TICKS=${_fw_live_ticks}
                   -DCRANE_SERVO_FW_DWELL_TICKS=${_fw_dwell}
                   -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER}
                   -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
set_tests_properties(firmware.posix-float.build PROPERTIES
  FIXTURES_SETUP firmware_posix
  TIMEOUT 600)
foreach(_mode trips overrun)
  add_test(NAME firmware.posix-float.live_${_mode}
           COMMAND ${CMAKE_COMMAND} -DFW=${_posix_fw}/crane_servo_fw -DMODE=${_mode}
                   -DDWELL=${_fw_dwell} -P ${PROJECT_SOURCE_DIR}/firmware_sim/tools/check_live_loop.cmake)
  set_tests_properties(firmware.posix-float.live_${_mode} PROPERTIES
    FIXTURES_REQUIRED firmware_posix
    TIMEOUT 60)
endforeach()

# Misuse of the replay mode (issue 13 findings 2, 3, 10: values the scalar cannot hold,
# reserved fields, unknown hoist zones, trailing bytes, a missing input, write errors), on the
# float image above and on a fixed-point one (where the conversion at the edge matters).
set(_posix_fixed_fw ${CMAKE_BINARY_DIR}/firmware/posix-fixed)
add_test(NAME firmware.posix-fixed.build
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${PROJECT_SOURCE_DIR}/firmware_sim ${_posix_fixed_fw}
                 --build-generator ${CMAKE_GENERATOR}
                 --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                 --build-noclean
                 --build-options
                   -DCRANE_SERVO_BOARD=posix -DCRANE_SERVO_SCALAR=fixed
                   -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER}
                   -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
set_tests_properties(firmware.posix-fixed.build PROPERTIES
  FIXTURES_SETUP firmware_posix_fixed
  TIMEOUT 600)
add_test(NAME firmware.posix-fixed.replay_misuse
         COMMAND ${_posix_fixed_fw}/replay_misuse ${_posix_fixed_fw}/crane_servo_fw ${_posix_fixed_fw})
set_tests_properties(firmware.posix-fixed.replay_misuse PROPERTIES
  FIXTURES_REQUIRED firmware_posix_fixed TIMEOUT 60)
add_test(NAME firmware.posix-float.replay_misuse
         COMMAND ${_posix_fw}/replay_misuse ${_posix_fw}/crane_servo_fw ${_posix_fw})
set_tests_properties(firmware.posix-float.replay_misuse PROPERTIES
  FIXTURES_REQUIRED firmware_posix TIMEOUT 60)

# HIL mode of the firmware (app/hil_session.cpp, docs/serial_protocol.md): the link watchdog
# alone, then a scripted host (firmware_sim/tests/hil_peer.cpp, built with the posix-float
# image) driving `crane_servo_fw --hil` over pipes and a pty, and the mps2 images under QEMU
# -icount on UART0 (the peer listens on 127.0.0.1, QEMU connects to it).
add_test(NAME firmware.posix-float.link_watchdog COMMAND ${_posix_fw}/test_link_watchdog)
set_tests_properties(firmware.posix-float.link_watchdog PROPERTIES FIXTURES_REQUIRED firmware_posix)
add_test(NAME firmware.posix-float.seq_order COMMAND ${_posix_fw}/test_seq_order)
set_tests_properties(firmware.posix-float.seq_order PROPERTIES FIXTURES_REQUIRED firmware_posix)
foreach(_link stdio pty)
  add_test(NAME firmware.posix-float.hil_${_link}
           COMMAND ${_posix_fw}/hil_peer ${_posix_fw}/crane_servo_fw ${_link})
  set_tests_properties(firmware.posix-float.hil_${_link} PROPERTIES
    FIXTURES_REQUIRED firmware_posix TIMEOUT 60)
endforeach()
find_program(CRANE_SERVO_QEMU_ARM qemu-system-arm)
if(NOT _arm_missing)
  foreach(_img "an386-float|mps2-an386" "an385-fixed|mps2-an385")
    string(REPLACE "|" ";" _fields "${_img}")
    list(GET _fields 0 _name)
    list(GET _fields 1 _machine)
    add_test(NAME firmware.${_name}.hil_qemu
             COMMAND ${_posix_fw}/hil_peer --qemu ${CRANE_SERVO_QEMU_ARM} ${_machine}
                     ${CMAKE_BINARY_DIR}/firmware/${_name}/crane_servo_fw.elf icount)
    set_tests_properties(firmware.${_name}.hil_qemu PROPERTIES
      FIXTURES_REQUIRED "firmware_posix;firmware_${_name}" TIMEOUT 120)
  endforeach()
endif()

# ---- find_package(crane_servo) from an installed tree -----------------------------------------
set(_prefix ${CMAKE_BINARY_DIR}/find_package_prefix)
set(_consumer_dir ${CMAKE_BINARY_DIR}/find_package_consumer)
add_test(NAME find_package.install
         COMMAND ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${_prefix})
set_tests_properties(find_package.install PROPERTIES FIXTURES_SETUP crane_servo_installed)

add_test(NAME find_package.build_consumer
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/find_package_consumer
                                  ${_consumer_dir}
                 --build-generator ${CMAKE_GENERATOR}
                 --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                 --build-noclean
                 --build-options
                   -DCMAKE_PREFIX_PATH=${_prefix}
                   -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
set_tests_properties(find_package.build_consumer PROPERTIES
  FIXTURES_REQUIRED crane_servo_installed
  FIXTURES_SETUP crane_servo_consumer)

add_test(NAME find_package.run_consumer COMMAND ${_consumer_dir}/crane_servo_consumer)
set_tests_properties(find_package.run_consumer PROPERTIES FIXTURES_REQUIRED crane_servo_consumer)

# ---- C users: plain C projects on the installed package, with Eigen hidden ------------------
# find_package(crane_servo) must work without Eigen, and the static C ABI must link from C
# (libm in its link interface).
set(_c_consumer_dir ${CMAKE_BINARY_DIR}/consumers/c_find_package)
add_test(NAME consumer.c_find_package.build
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumers/c_find_package
                                  ${_c_consumer_dir}
                 --build-generator ${CMAKE_GENERATOR}
                 --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                 --build-noclean
                 --build-options
                   -DCMAKE_PREFIX_PATH=${_prefix}
                   -DCMAKE_DISABLE_FIND_PACKAGE_Eigen3=ON
                   -DCRANE_SERVO_GAINS_DIR=${PROJECT_SOURCE_DIR}/firmware_sim/config
                   -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER})
set_tests_properties(consumer.c_find_package.build PROPERTIES
  FIXTURES_REQUIRED crane_servo_installed
  FIXTURES_SETUP c_consumer)
add_test(NAME consumer.c_find_package.run COMMAND ${_c_consumer_dir}/crane_servo_c_consumer)
set_tests_properties(consumer.c_find_package.run PROPERTIES FIXTURES_REQUIRED c_consumer)

# The README's C snippet, extracted from README.md by the consumer's configure step.
set(_snippet_dir ${CMAKE_BINARY_DIR}/consumers/readme_snippet)
add_test(NAME consumer.readme_snippet.build
         COMMAND ${CMAKE_CTEST_COMMAND}
                 --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/consumers/readme_snippet
                                  ${_snippet_dir}
                 --build-generator ${CMAKE_GENERATOR}
                 --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                 --build-noclean
                 --build-options
                   -DCMAKE_PREFIX_PATH=${_prefix}
                   -DCMAKE_DISABLE_FIND_PACKAGE_Eigen3=ON
                   -DCRANE_SERVO_README=${PROJECT_SOURCE_DIR}/README.md
                   -DCRANE_SERVO_GAINS_DIR=${PROJECT_SOURCE_DIR}/firmware_sim/config
                   -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER})
set_tests_properties(consumer.readme_snippet.build PROPERTIES
  FIXTURES_REQUIRED crane_servo_installed
  FIXTURES_SETUP readme_snippet)
add_test(NAME consumer.readme_snippet.run COMMAND ${_snippet_dir}/crane_servo_readme_snippet)
set_tests_properties(consumer.readme_snippet.run PROPERTIES FIXTURES_REQUIRED readme_snippet)

# ---- Serial HIL protocol (include/crane_servo/wire/, docs/serial_protocol.md) ----------------
# tests/cpp/test_wire.cpp is picked up above (with its ASan twin); the cross-check tool for
# pytest (tests/python/test_wire_protocol.py builds it itself too, from tests/wire):
add_subdirectory(wire)

# The same headers for Cortex-M with -Werror, then the nm check (no heap, no exceptions).
if(NOT _arm_missing)
  foreach(_core "m4f|-mcpu=cortex-m4;-mthumb;-mfloat-abi=hard;-mfpu=fpv4-sp-d16"
                "m0|-mcpu=cortex-m0;-mthumb;-mfloat-abi=soft")
    string(REPLACE "|" ";" _fields "${_core}")
    list(GET _fields 0 _name)
    list(REMOVE_AT _fields 0)
    set(_obj ${CMAKE_BINARY_DIR}/wire_cross_${_name}.o)
    add_test(NAME cross.cortex-${_name}.wire.build
             COMMAND ${CRANE_SERVO_ARM_GXX} ${_fields} -std=c++17 -O2 -fno-exceptions -fno-rtti
                     -Wall -Wextra -Wpedantic -Werror
                     -I${PROJECT_SOURCE_DIR}/include -I${PROJECT_SOURCE_DIR}/firmware_sim/config
                     -c ${CMAKE_CURRENT_SOURCE_DIR}/wire/wire_cross.cpp -o ${_obj})
    set_tests_properties(cross.cortex-${_name}.wire.build PROPERTIES FIXTURES_SETUP wire_${_name})
    add_test(NAME cross.cortex-${_name}.wire.check_no_heap
             COMMAND ${CMAKE_COMMAND} -DFILE=${_obj} -DNM=${CRANE_SERVO_ARM_NM}
                     "-DREQUIRE=wire_cross_step;wire_cross_hash" -P ${CRANE_SERVO_CHECK_NO_HEAP})
    set_tests_properties(cross.cortex-${_name}.wire.check_no_heap PROPERTIES
      FIXTURES_REQUIRED wire_${_name})
  endforeach()
endif()

# libFuzzer run of the frame parser under ASan + UBSan (clang; `make fuzz` runs >= 10^7 inputs).
# clang is part of the test suite like the arm tools: missing under CI is a configure error.
find_program(CRANE_SERVO_CLANGXX clang++)
find_program(CRANE_SERVO_CLANG clang)
if(NOT CRANE_SERVO_CLANGXX OR NOT CRANE_SERVO_CLANG)
  if("$ENV{CI}" STREQUAL "true")
    message(FATAL_ERROR "crane_servo: clang++ not found: the parser fuzz test cannot run "
                        "(scripts/install_system_packages.sh installs clang, libclang-rt-14-dev)")
  endif()
  add_test(NAME fuzz.clang_present
           COMMAND ${CMAKE_COMMAND} -E echo "missing: clang++ (parser fuzz test not run)")
  set_tests_properties(fuzz.clang_present PROPERTIES WILL_FAIL ON)
else()
  set(_fuzz_dir ${CMAKE_BINARY_DIR}/fuzz)
  add_test(NAME fuzz.frame_reader.build
           COMMAND ${CMAKE_CTEST_COMMAND}
                   --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/fuzz ${_fuzz_dir}
                   --build-generator ${CMAKE_GENERATOR}
                   --build-makeprogram ${CMAKE_MAKE_PROGRAM}
                   --build-noclean
                   --build-options -DCMAKE_CXX_COMPILER=${CRANE_SERVO_CLANGXX}
                                   -DCMAKE_C_COMPILER=${CRANE_SERVO_CLANG})
  set_tests_properties(fuzz.frame_reader.build PROPERTIES FIXTURES_SETUP fuzz_build TIMEOUT 900)
  add_test(NAME fuzz.frame_reader.short
           COMMAND ${_fuzz_dir}/fuzz_frame_reader -runs=200000 -seed=1 -print_final_stats=1)
  set_tests_properties(fuzz.frame_reader.short PROPERTIES FIXTURES_REQUIRED fuzz_build TIMEOUT 300)
  # The C ABI and the replay reader (issue 13), from the committed seeds, a short fixed number
  # of inputs each (`make fuzz` runs >= 10^7 C ABI calls and 10^6 replay inputs). The seeds
  # are read, never written: libFuzzer adds new inputs to the first directory only.
  foreach(_t "c_abi|c_abi|20000" "replay_fixed|replay|20000" "replay_float|replay|20000")
    string(REPLACE "|" ";" _f "${_t}")
    list(GET _f 0 _name)
    list(GET _f 1 _seeds)
    list(GET _f 2 _runs)
    file(MAKE_DIRECTORY ${_fuzz_dir}/ctest_corpus_${_name})
    add_test(NAME fuzz.${_name}.short
             COMMAND ${_fuzz_dir}/fuzz_${_name} -runs=${_runs} -seed=1 -print_final_stats=1
                     ${_fuzz_dir}/ctest_corpus_${_name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${_seeds})
    set_tests_properties(fuzz.${_name}.short PROPERTIES FIXTURES_REQUIRED fuzz_build TIMEOUT 300)
  endforeach()
endif()

cmake_minimum_required(VERSION 3.16)
# Fails if an ELF file or archive references the heap or C++ exception support.
#
#   cmake -DFILE=<elf or archive> [-DNM=<nm tool>] [-DREQUIRE=<sym>;<sym>...]
#         -P check_no_heap.cmake
#
# Every symbol nm lists (defined or undefined) is matched against the forbidden names below.
# The check refuses to pass vacuously: nm must list at least one symbol, and every symbol of
# REQUIRE must be defined in FILE (so a wrong or empty file cannot pass).
if(NOT DEFINED FILE)
  message(FATAL_ERROR "check_no_heap: pass -DFILE=<elf or archive>")
endif()
if(NOT EXISTS "${FILE}")
  message(FATAL_ERROR "check_no_heap: ${FILE} does not exist")
endif()
if(NOT DEFINED NM OR NM STREQUAL "")
  set(NM nm)
endif()

execute_process(COMMAND "${NM}" "${FILE}"
                OUTPUT_VARIABLE _nm_out
                ERROR_VARIABLE _nm_err
                RESULT_VARIABLE _nm_rc)
if(NOT _nm_rc EQUAL 0)
  message(FATAL_ERROR "check_no_heap: ${NM} failed (${_nm_rc}): ${_nm_err}")
endif()

# Heap: the C allocator (with newlib's reentrant variants) and operator new/delete.
# Exceptions: allocation, throw, catch, personality routine and unwinder.
set(_forbidden
  "malloc" "free" "calloc" "realloc" "aligned_alloc" "posix_memalign" "memalign"
  "_malloc_r" "_free_r" "_calloc_r" "_realloc_r" "_memalign_r"
  "_Znw.*" "_Zna.*" "_Zdl.*" "_Zda.*"
  "__cxa_allocate_exception" "__cxa_free_exception" "__cxa_throw" "__cxa_rethrow"
  "__cxa_begin_catch" "__cxa_end_catch" "__gxx_personality.*" "_Unwind_.*"
  "__aeabi_unwind_cpp_pr.*")
list(JOIN _forbidden "|" _forbidden_regex)
set(_forbidden_regex "^(${_forbidden_regex})$")

string(REPLACE "\n" ";" _lines "${_nm_out}")
set(_count 0)
set(_defined "")
set(_offending "")
foreach(_line IN LISTS _lines)
  # "<address or blanks> <type> <name>", e.g. "00000000 T cs_step_f" or "         U malloc".
  if(_line MATCHES "^[0-9A-Fa-f ]* ([A-Za-z?-]) ([^ ]+)$")
    set(_type "${CMAKE_MATCH_1}")
    set(_name "${CMAKE_MATCH_2}")
    math(EXPR _count "${_count} + 1")
    if(NOT _type STREQUAL "U" AND NOT _type STREQUAL "w" AND NOT _type STREQUAL "v")
      list(APPEND _defined "${_name}")
    endif()
    # Placement new (_ZnwmPv, _ZnajPv, ...) only constructs in given memory: allowed.
    if(_name MATCHES "${_forbidden_regex}" AND NOT _name MATCHES "^_Zn[wa][jm]Pv$")
      list(APPEND _offending "${_type} ${_name}")
    endif()
  endif()
endforeach()

if(_count EQUAL 0)
  message(FATAL_ERROR "check_no_heap: ${NM} listed no symbols in ${FILE}; "
                      "refusing to pass a vacuous check")
endif()
foreach(_symbol IN LISTS REQUIRE)
  if(NOT _symbol IN_LIST _defined)
    message(FATAL_ERROR "check_no_heap: ${FILE} does not define ${_symbol}; wrong file?")
  endif()
endforeach()
if(_offending)
  list(REMOVE_DUPLICATES _offending)
  list(JOIN _offending "\n  " _report)
  # The fixed phrase comes first so that CMake's line wrapping of a long path cannot split it.
  message(FATAL_ERROR "check_no_heap: heap or exception support referenced\n"
                      "  in ${FILE}:\n  ${_report}")
endif()
message(STATUS "check_no_heap: ${FILE}: ${_count} symbols, no heap, no exceptions")

# Fallback of ../cmake/check_no_heap.cmake (used only when that file is absent):
#   cmake -DFILE=<elf> [-DNM=arm-none-eabi-nm] -P check_no_heap.cmake
# Fails when the ELF defines or references heap or C++ exception-support symbols.
if(NOT FILE)
  message(FATAL_ERROR "usage: cmake -DFILE=<elf> -P check_no_heap.cmake")
endif()
if(NOT NM)
  set(NM arm-none-eabi-nm)
endif()
execute_process(COMMAND ${NM} ${FILE} OUTPUT_VARIABLE _syms RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0)
  message(FATAL_ERROR "${NM} ${FILE} failed (${_rc})")
endif()
set(_bad "")
string(REPLACE "\n" ";" _lines "${_syms}")
foreach(_line IN LISTS _lines)
  string(REGEX REPLACE "^.* " "" _sym "${_line}")
  if(_sym MATCHES "^_?_?(malloc|free|calloc|realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_sbrk|_sbrk_r|memalign|posix_memalign|aligned_alloc)$"
     OR _sym MATCHES "^_Zn[wa]" OR _sym MATCHES "^_Zd[la]"
     OR _sym MATCHES "^__cxa_(allocate_exception|throw|begin_catch|end_catch|rethrow|free_exception)$"
     OR _sym MATCHES "^__gxx_personality" OR _sym MATCHES "^_Unwind_")
    list(APPEND _bad "${_sym}")
  endif()
endforeach()
if(_bad)
  list(REMOVE_DUPLICATES _bad)
  message(FATAL_ERROR "${FILE}: heap/exception symbols: ${_bad}")
endif()
message(STATUS "${FILE}: no heap or exception symbols")

# Checks that CTest runs what the Catch binary holds (issue 16): every CTest entry that runs the
# Catch binary must select at least one TEST_CASE, and together the entries must select every
# TEST_CASE that is not hidden. A TEST_CASE name with ';' or '\' once split into CTest entries that
# matched nothing; Catch printed "No tests ran", exited 0, and CTest counted a pass.
#
# cmake -DBUILD_DIR=build/ci -DTEST_BINARY=build/ci/tests/motiondb_tests [-DCTEST=ctest]
#       -P tools/check_ctest_entries.cmake     (tools/check_ctest_entries.sh runs this)
#
# Each entry's own arguments after the binary are given back to Catch with --list-test-names-only,
# so Catch itself decides what the entry's filter selects.
cmake_minimum_required(VERSION 3.19)  # string(JSON)
foreach(required BUILD_DIR TEST_BINARY)
  if(NOT DEFINED ${required})
    message(FATAL_ERROR "check_ctest_entries: -D${required}=... is required")
  endif()
endforeach()
if(NOT DEFINED CTEST)
  get_filename_component(cmake_bin "${CMAKE_COMMAND}" DIRECTORY)
  set(CTEST "${cmake_bin}/ctest")
endif()
get_filename_component(binary "${TEST_BINARY}" REALPATH)

# Catch's names for the filter arguments in the list variable `args_var` (one per line; a ';' in
# a name shows as "{semicolon}" so that CMake's lists keep it whole).
function(catch_names out args_var)
  execute_process(COMMAND "${binary}" ${${args_var}} --list-test-names-only
                  OUTPUT_VARIABLE text ERROR_VARIABLE error RESULT_VARIABLE result)
  if(NOT result MATCHES "^[0-9]+$")
    message(FATAL_ERROR "check_ctest_entries: ${binary} --list-test-names-only: ${result}\n"
                        "${error}")
  endif()
  string(REPLACE ";" "{semicolon}" text "${text}")
  string(REGEX REPLACE "\r?\n$" "" text "${text}")
  string(REGEX REPLACE "\r?\n" ";" names "${text}")
  set(${out} "${names}" PARENT_SCOPE)
endfunction()

execute_process(COMMAND "${CTEST}" --show-only=json-v1 WORKING_DIRECTORY "${BUILD_DIR}"
                OUTPUT_VARIABLE json RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "check_ctest_entries: ctest --show-only=json-v1 in ${BUILD_DIR} failed")
endif()

set(no_args "")
catch_names(all_names no_args)
list(LENGTH all_names all_count)
set(covered "")
set(entries 0)
set(unmatched "")
string(JSON tests_count LENGTH "${json}" tests)
math(EXPR last "${tests_count} - 1")
foreach(i RANGE ${last})
  string(JSON test GET "${json}" tests ${i})  # then parse the small object, not the whole list
  string(JSON name GET "${test}" name)
  string(JSON command ERROR_VARIABLE no_command GET "${test}" command)
  if(no_command)
    continue()
  endif()
  string(JSON command_count LENGTH "${command}")
  if(command_count EQUAL 0)
    continue()
  endif()
  math(EXPR command_last "${command_count} - 1")
  set(binary_at -1)
  set(args "")
  foreach(j RANGE ${command_last})
    string(JSON arg GET "${command}" ${j})
    if(binary_at GREATER -1)
      string(REPLACE ";" "\\;" arg "${arg}")  # kept whole when args is expanded
      list(APPEND args "${arg}")
    elseif(EXISTS "${arg}" AND NOT IS_DIRECTORY "${arg}")
      get_filename_component(real "${arg}" REALPATH)
      if(real STREQUAL binary)
        set(binary_at ${j})
      endif()
    endif()
  endforeach()
  if(binary_at EQUAL -1)
    continue()  # not a Catch entry (CLI tests, this check, ...)
  endif()
  math(EXPR entries "${entries} + 1")
  catch_names(selected args)
  if(selected STREQUAL "")
    string(REPLACE ";" "{semicolon}" shown "${name}")
    list(APPEND unmatched "${shown}")
  endif()
  list(APPEND covered "${selected}")
endforeach()

set(missing "")
foreach(test IN LISTS all_names)
  list(FIND covered "${test}" at)
  if(at EQUAL -1)
    list(APPEND missing "${test}")
  endif()
endforeach()

list(LENGTH unmatched unmatched_count)
list(LENGTH missing missing_count)
message("check_ctest_entries: ${entries} CTest entries run ${binary}; ${all_count} TEST_CASEs "
        "not hidden; entries selecting no TEST_CASE: ${unmatched_count}; TEST_CASEs no entry "
        "selects: ${missing_count}")
foreach(entry IN LISTS unmatched)
  message("  entry selects no TEST_CASE: '${entry}'")
endforeach()
foreach(test IN LISTS missing)
  message("  TEST_CASE run by no entry: '${test}'")
endforeach()
if(entries EQUAL 0 OR unmatched_count GREATER 0 OR missing_count GREATER 0)
  message(FATAL_ERROR "check_ctest_entries: CTest does not run what ${binary} holds")
endif()

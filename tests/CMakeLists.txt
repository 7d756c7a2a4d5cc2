# Test executables are few (PCL headers are heavy): one per room, from
# tests/{unit,property,cli}/test_<room>_*.cpp. Each links only the rooms it needs, so one
# room's tests build while another room is being changed.
find_package(GTest REQUIRED)
include(GoogleTest)

set(SPHERECAL_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
# The test files' own code (fixtures, assertions, data set-up) is compiled at -O1: the library
# and the executable they test keep the build type's flags (-O3 in Release). IEEE arithmetic is
# the same at either level (SSE2, no fast-math, no FMA), so expected values do not change.
# The nine test batches' compile steps: 214.5 s (d77d448's CI dry run) -> 157.9 s (a4e2a5e, a
# clean build), bench/setup/ninja-times.sh BUILD tests/CMakeFiles. Empty keeps the build type's.
set(SPHERECAL_TEST_CODE_OPT "-O1" CACHE STRING "Optimisation flag for the test executables' own files")

function(spherecal_test room)
  file(GLOB _src CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_${room}_*.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/property/test_${room}_*.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_${room}_*.cpp)
  if(NOT _src)
    return()
  endif()
  add_executable(test_${room} ${_src})
  target_link_libraries(test_${room} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main GTest::gmock)
  target_include_directories(test_${room} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(SPHERECAL_TEST_CODE_OPT)
    target_compile_options(test_${room} PRIVATE ${SPHERECAL_TEST_CODE_OPT})
  endif()
  if(SPHERECAL_UNITY_TESTS)
    set_target_properties(test_${room} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${SPHERECAL_UNITY_TESTS_BATCH})
  endif()
  target_compile_definitions(test_${room} PRIVATE
    SPHERECAL_BIN="$<TARGET_FILE:spherecal_cli>"
    SPHERECAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SPHERECAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(SPHERECAL_SANITIZE OR SPHERECAL_FUZZ)
    # the instrumented executable takes PCL's templates from PCL's libraries (tools/CMakeLists.txt)
    # and allocates through the sanitizers' allocator, not glibc's
    target_compile_definitions(test_${room} PRIVATE SPHERECAL_CLI_LOADS_PCL=1 SPHERECAL_CLI_INSTRUMENTED=1)
  endif()
  gtest_discover_tests(test_${room} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${room})
endfunction()

spherecal_test(io spherecal_io)
spherecal_test(cell_io spherecal_cell_io)
spherecal_test(fit spherecal_profile)
spherecal_test(registration spherecal_registration)
spherecal_test(sim spherecal_sim spherecal_profile)
spherecal_test(calibration spherecal)
spherecal_test(cli spherecal)
spherecal_test(report spherecal_report spherecal_sim z)  # z: the tests decode PNG screenshots
spherecal_test(planning spherecal_planning spherecal)
if(TARGET test_planning)
  add_dependencies(test_planning spherecal_cli)
endif()
if(TARGET test_report)
  add_dependencies(test_report spherecal_cli)
endif()
if(TARGET test_cli)
  add_dependencies(test_cli spherecal_cli)
endif()

# The embed sample: install this build into a scratch prefix, then configure, build and run
# samples/embed against it with find_package(spherecal), as a downstream user would.
add_test(NAME embed_sample
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${PROJECT_BINARY_DIR}/embed-test
    -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_sample.cmake)
set_tests_properties(embed_sample PROPERTIES LABELS embed TIMEOUT 900)

# README command 1's build from PCL's headers alone (cmake/PCLHeaders.cmake), forced on the
# installed headers: configures and compiles, refuses the tests and a folder without headers.
add_test(NAME pcl_headers_only
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/setup/pcl_headers_only.sh ${PROJECT_SOURCE_DIR}
    ${PROJECT_BINARY_DIR}/pcl-headers-only-test)
set_tests_properties(pcl_headers_only PROPERTIES LABELS setup TIMEOUT 600)

# The release executable under Valgrind's memcheck (tests/memcheck/memcheck_cli.sh): every
# command on the sample and simulated sets, every reader on the fuzz seeds. Exit 77
# (valgrind missing) shows as skipped. Not in the instrumented builds: ASan and memcheck do
# not mix.
if(NOT (SPHERECAL_SANITIZE OR SPHERECAL_FUZZ))
  foreach(group IN ITEMS commands readers)
    add_test(NAME memcheck_${group}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/memcheck/memcheck_cli.sh ${group} $<TARGET_FILE:spherecal_cli>
        ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/memcheck-${group})
    # COST: started first, so that the two long runs overlap the rest of the suite under -j2
    set_tests_properties(memcheck_${group} PROPERTIES LABELS memcheck SKIP_RETURN_CODE 77 TIMEOUT 900 COST 1000)
  endforeach()
endif()

# docs/batch.md's Slurm job array (scripts/slurm/batch.sbatch) on a one-node cluster on
# localhost, started by the script; exit 77 (Slurm or munge cannot run here) shows as skipped.
add_test(NAME slurm_array
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_array_test.sh $<TARGET_FILE:spherecal_cli>)
set_tests_properties(slurm_array PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 180)

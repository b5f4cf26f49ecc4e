# Test executables, one per library; tests sit under the same path as the code they test.
# Benchmarks (server/cli/bench) are not tests: they build into `magbrush bench ...` and never run here.
find_package(GTest REQUIRED)
include(GoogleTest)

set(MAGBRUSH_TEST_UNITY_BATCH 8 CACHE STRING
  "Test files per translation unit of a test executable (0: no unity build)")

# magbrush_test_exe(NAME DIRS d1 [d2...] [EXCLUDE e1...] LIBS l1 [l2...])
function(magbrush_test_exe name)
  cmake_parse_arguments(T "" "" "DIRS;EXCLUDE;LIBS" ${ARGN})
  set(srcs "")
  foreach(dir ${T_DIRS})
    file(GLOB_RECURSE s CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
    list(APPEND srcs ${s})
  endforeach()
  foreach(dir ${T_EXCLUDE})
    list(FILTER srcs EXCLUDE REGEX "/${dir}/")
  endforeach()
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  # The tests' own files at -O1 in the Release build (the last -O wins over the -O3 of
  # CMAKE_CXX_FLAGS_RELEASE): they are not benchmarks, and the libraries they link, where the
  # physics runs, keep -O3. No floating-point result changes: without -march there is no fused
  # multiply-add to contract into, and GCC reorders no floating-point sum at any -O without
  # -ffast-math. The sanitizer build sets its own -O1 for every file (scripts/test).
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)
  # Unity build: MAGBRUSH_TEST_UNITY_BATCH test files compiled as one translation unit, so that
  # GoogleTest, nlohmann/json and Eigen are parsed once per batch instead of once per file
  # (0: one translation unit per file, for editing one test). Each test file keeps its helpers
  # in a namespace of its own, so files of one batch cannot clash.
  # <httplib.h> includes glibc's <resolv.h>, whose macro _res (the resolver's state) breaks
  # Eigen's headers, which name parameters _res, when a later file of the batch includes them;
  # no test uses the resolver's state, so the macro ends with the file that brought it.
  if(MAGBRUSH_TEST_UNITY_BATCH GREATER 0)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON
      UNITY_BUILD_BATCH_SIZE ${MAGBRUSH_TEST_UNITY_BATCH}
      UNITY_BUILD_CODE_AFTER_INCLUDE "#undef _res")
  endif()
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MAGBRUSH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    MAGBRUSH_BINARY="${CMAKE_BINARY_DIR}/magbrush")
  # Some tests run the real executable, so building a test binary builds `magbrush` too (not
  # in the sanitizer build: scripts/test runs those tests in the Release pass only). With Ninja
  # only the test binary's link waits for it, not its sources (add_dependencies holds back
  # every compile of the target until magbrush is linked); Make needs the target dependency.
  if(NOT MAGBRUSH_SANITIZE)
    if(CMAKE_GENERATOR MATCHES "Ninja")
      set_property(TARGET ${name} APPEND PROPERTY LINK_DEPENDS $<TARGET_FILE:magbrush>)
    else()
      add_dependencies(${name} magbrush)
    endif()
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

magbrush_test_exe(engine_tests DIRS engine
  EXCLUDE engine/magnetics engine/electric engine/io engine/render engine/scene
  LIBS magbrush_engine)
magbrush_test_exe(io_tests DIRS engine/io LIBS magbrush_io)
magbrush_test_exe(render_tests DIRS engine/render LIBS magbrush_render)
magbrush_test_exe(magnetics_tests DIRS engine/magnetics LIBS magbrush_magnetics)
magbrush_test_exe(electric_tests DIRS engine/electric LIBS magbrush_electric)
magbrush_test_exe(scene_tests DIRS engine/scene LIBS magbrush_scene)
magbrush_test_exe(jobs_tests DIRS jobs LIBS magbrush_queue)
magbrush_test_exe(server_tests DIRS server LIBS magbrush_server)

# The Slurm scale-out test (tests/slurm/slurm_test.sh, about a minute): its own munged, slurmctld
# and slurmd on a one-node configuration in a temp dir, a real server, a sweep whose only workers
# are array tasks, one of them scancelled mid-job. Exit 77 (skipped, with the reason) without root
# or Slurm. RUN_SERIAL: the array takes every core of the machine.
if(NOT MAGBRUSH_SANITIZE)
  add_test(NAME SlurmArray.ScancelledTaskResumesOnAnotherTaskAndEveryJobSucceedsOnce
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh ${CMAKE_BINARY_DIR}/magbrush)
  set_tests_properties(SlurmArray.ScancelledTaskResumesOnAnotherTaskAndEveryJobSucceedsOnce
    PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()

# scripts/validate in its quick form (tests/validate/validate_quick_test.sh, well under a
# minute): the stand-in scene's Table I and coercivity studies on a real server with two local
# workers, every output file checked, then a rerun that finds every job done. Not RUN_SERIAL
# (it would add its whole time to the suite's); COST starts it early on a clean clone.
if(NOT MAGBRUSH_SANITIZE)
  add_test(NAME Validate.QuickFormOnTheStandInScene
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/validate/validate_quick_test.sh ${CMAKE_BINARY_DIR}/magbrush)
  set_tests_properties(Validate.QuickFormOnTheStandInScene PROPERTIES TIMEOUT 300 COST 30)
endif()

# After every gtest_discover_tests above: the costs of the long tests, so that ctest -j starts
# them first (tests/test_costs.cmake).
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/test_costs.cmake)

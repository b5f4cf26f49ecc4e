# Test executables, one per area; tests sit under the same path as the code they test.
# Benchmarks (tests/bench) are not tests: they build into `magbrush bench ...` and never run here.
find_package(GTest REQUIRED)
include(GoogleTest)

function(magbrush_test_exe name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    MAGBRUSH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    MAGBRUSH_BINARY="$<TARGET_FILE:magbrush>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

magbrush_test_exe(engine_tests engine magbrush_engine)
magbrush_test_exe(jobs_tests jobs magbrush_jobs magbrush_engine)
magbrush_test_exe(server_tests server magbrush_server magbrush_jobs magbrush_engine)

# The HTTP service (library) and the one `magbrush` executable with its subcommands.
# Each subcommand is one file in commands/ that registers itself (command_registry.h);
# benchmarks live in tests/bench/ and are compiled into the executable as `magbrush bench ...`.
file(GLOB_RECURSE SERVER_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/*.cc)
if(SERVER_LIB_SOURCES)
  add_library(magbrush_server STATIC ${SERVER_LIB_SOURCES})
  target_include_directories(magbrush_server PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(magbrush_server PUBLIC magbrush_scene magbrush_queue PkgConfig::HTTPLIB Threads::Threads)
else()
  add_library(magbrush_server INTERFACE)
  target_link_libraries(magbrush_server INTERFACE magbrush_scene magbrush_queue)
endif()

file(GLOB COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cc)
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/bench/*.cc)
add_executable(magbrush main.cc command_registry.cc ${COMMAND_SOURCES} ${BENCH_SOURCES})
target_include_directories(magbrush PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/tests/bench)
target_link_libraries(magbrush PRIVATE magbrush_server magbrush_scene magbrush_queue magbrush_render
  magbrush_engine CLI11::CLI11)
set_target_properties(magbrush PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# The job model, as two libraries:
#   magbrush_jobspec  job and sweep specs, the spec hash: what a job is (the scene,
#                     engine/scene, is built from it)
#   magbrush_queue    the SQLite job queue: what becomes of jobs (no physics)
# Dependencies: engine modules <- magbrush_jobspec <- magbrush_scene (engine/scene) and
# magbrush_jobspec <- magbrush_queue; the server links the scene and the queue.
set(QUEUE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/queue.cc ${CMAKE_CURRENT_SOURCE_DIR}/sqlite.cc)
file(GLOB_RECURSE JOBSPEC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(REMOVE_ITEM JOBSPEC_SOURCES ${QUEUE_SOURCES})

add_library(magbrush_jobspec STATIC ${JOBSPEC_SOURCES})
target_include_directories(magbrush_jobspec PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(magbrush_jobspec PUBLIC magbrush_magnetics magbrush_electric
  nlohmann_json::nlohmann_json PRIVATE OpenSSL::Crypto)

add_library(magbrush_queue STATIC ${QUEUE_SOURCES})
target_link_libraries(magbrush_queue PUBLIC magbrush_jobspec SQLite::SQLite3)

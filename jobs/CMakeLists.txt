# magbrush_jobs: job and sweep specs, the SQLite queue, the job runner.
file(GLOB_RECURSE JOBS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(JOBS_SOURCES)
  add_library(magbrush_jobs STATIC ${JOBS_SOURCES})
  target_include_directories(magbrush_jobs PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(magbrush_jobs PUBLIC magbrush_magnetics magbrush_electric magbrush_io
    SQLite::SQLite3 PRIVATE OpenSSL::Crypto)
else()
  add_library(magbrush_jobs INTERFACE)
  target_link_libraries(magbrush_jobs INTERFACE magbrush_magnetics magbrush_electric)
endif()

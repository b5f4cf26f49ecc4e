# The DEM engine, as a few libraries so that each builds and tests on its own:
#   magbrush_engine     core, particles, neighbours, contact/vdW/gravity/walls, integration, runs
#   magbrush_magnetics  magnet field B(x) and induced dipoles (eqs 9-12); no HDF5, no cairo
#   magbrush_electric   finite-difference electric potential (eqs 14-16)
#   magbrush_io         HDF5 (H5MD) result files, XDMF sidecars, checkpoints, field-map writer
#   magbrush_render     PNG/SVG pictures through cairo (field maps, brush snapshots)
#   magbrush_scene      the nip case built from a job spec (jobs/job_spec.h), its run driver,
#                       statistics and summary: spec -> scene -> engine -> result
# Sources are globbed per folder so that each new model is one new file and nothing else.
set(CORE_DIRS core particles neighbors forces integrate diagnostics sim)
set(ENGINE_SOURCES "")
foreach(dir ${CORE_DIRS})
  file(GLOB_RECURSE s CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cc)
  list(APPEND ENGINE_SOURCES ${s})
endforeach()
add_library(magbrush_engine STATIC ${ENGINE_SOURCES} ${CMAKE_BINARY_DIR}/generated/build_info.cc)
add_dependencies(magbrush_engine magbrush_build_info)
target_include_directories(magbrush_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magbrush_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)

function(magbrush_engine_module name dir)
  file(GLOB_RECURSE s CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cc)
  if(s)
    add_library(${name} STATIC ${s})
    target_link_libraries(${name} PUBLIC magbrush_engine ${ARGN})
  else()
    add_library(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE magbrush_engine)
  endif()
endfunction()

magbrush_engine_module(magbrush_magnetics magnetics)
magbrush_engine_module(magbrush_electric electric)
magbrush_engine_module(magbrush_io io magbrush_magnetics hdf5::hdf5 nlohmann_json::nlohmann_json)
magbrush_engine_module(magbrush_render render magbrush_magnetics PkgConfig::CAIRO)
# The scene is built from a job spec: it links magbrush_jobspec (jobs/CMakeLists.txt; the
# spec's structs come from the modules above), never the queue.
magbrush_engine_module(magbrush_scene scene magbrush_jobspec magbrush_magnetics magbrush_electric
  magbrush_io)

# The batched contact law (pass 3 of the pair loop) vectorises on the SSE2 baseline only when
# GCC may evaluate both sides of its selects, i.e. when it may assume that floating-point
# operations do not trap. No floating-point trap is ever enabled, so no result changes.
set_source_files_properties(forces/particle_contacts.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)

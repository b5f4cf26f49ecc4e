# magbrush_engine: the DEM engine (particles, neighbours, forces, integration, scene, I/O).
# Sources are globbed so that each new model is one new file and nothing else.
file(GLOB_RECURSE ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(magbrush_engine STATIC ${ENGINE_SOURCES} ${CMAKE_BINARY_DIR}/generated/build_info.cc)
add_dependencies(magbrush_engine magbrush_build_info)
target_include_directories(magbrush_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(magbrush_engine PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  OpenMP::OpenMP_CXX hdf5::hdf5 PkgConfig::CAIRO)

# libFuzzer harnesses (issue 9), built only with -DMAGBRUSH_FUZZ=ON and clang, in a build
# directory of their own (scripts/test: build-fuzz):
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DMAGBRUSH_FUZZ=ON -DMAGBRUSH_BUILD_TESTS=OFF
#   cmake --build build-fuzz --target job_spec_fuzz sweep_fuzz http_api_fuzz
# The code under test is compiled here from its sources, with the fuzzer's coverage and
# ASan + UBSan, and only the files the harnesses reach (validating a spec reaches the magnet
# and dipole checks; the rest of the engine is not built).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "MAGBRUSH_FUZZ needs clang (CXX=clang++): libFuzzer is clang's")
endif()

set(MAGBRUSH_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -g -O1)
set(src ${CMAKE_SOURCE_DIR})
add_library(magbrush_fuzz_code STATIC
  ${src}/engine/core/error.cc
  ${CMAKE_BINARY_DIR}/generated/build_info.cc
  ${src}/engine/magnetics/magnet_config.cc
  ${src}/engine/magnetics/magnet_assembly.cc
  ${src}/engine/magnetics/magnet_block.cc
  ${src}/engine/magnetics/induced_dipole.cc
  ${src}/engine/magnetics/dipole_coupling.cc
  ${src}/engine/magnetics/external_field.cc
  ${src}/engine/neighbors/neighbor_list.cc
  ${src}/engine/particles/particle_store.cc
  ${src}/engine/forces/particle_contacts.cc
  ${src}/engine/forces/walls.cc
  ${src}/engine/magnetics/field_map.cc
  ${src}/engine/electric/permittivity.cc
  ${src}/engine/electric/nip_potential.cc
  ${src}/jobs/json_input.cc
  ${src}/jobs/job_spec.cc
  ${src}/jobs/fidelity.cc
  ${src}/jobs/study_spec.cc
  ${src}/jobs/sweep.cc
  ${src}/jobs/queue.cc
  ${src}/jobs/sqlite.cc
  ${src}/jobs/spec_hash.cc
  ${src}/server/http/api.cc
  ${src}/server/http/metrics.cc
  ${src}/server/http/file_body.cc
  ${src}/server/http/route.cc
  ${src}/server/http/routes_meta.cc
  ${src}/server/http/routes_jobs.cc
  ${src}/server/http/routes_sweeps.cc
  ${src}/server/http/routes_leases.cc
  ${src}/server/http/error_status.cc)
add_dependencies(magbrush_fuzz_code magbrush_build_info)
# The contact pass and the dipole pair loops have AVX2 paths selected at run time; clang
# refuses their vector arguments in functions compiled without AVX. Only the critical-step
# estimate and the spec checks are reached (automatic fidelity's time step), on machines that
# have AVX2 like every one this project runs on.
set_source_files_properties(${src}/engine/forces/particle_contacts.cc
  ${src}/engine/magnetics/dipole_coupling.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
target_include_directories(magbrush_fuzz_code PUBLIC ${src} ${src}/engine)
target_compile_options(magbrush_fuzz_code PUBLIC ${MAGBRUSH_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(magbrush_fuzz_code PUBLIC -fsanitize=address,undefined)
target_link_libraries(magbrush_fuzz_code PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  SQLite::SQLite3 PkgConfig::HTTPLIB Threads::Threads OpenMP::OpenMP_CXX OpenSSL::Crypto)

foreach(harness job_spec_fuzz sweep_fuzz http_api_fuzz)
  add_executable(${harness} ${harness}.cc)
  target_compile_options(${harness} PRIVATE -fsanitize=fuzzer)
  target_link_options(${harness} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${harness} PRIVATE MAGBRUSH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(${harness} PRIVATE magbrush_fuzz_code)
  set_target_properties(${harness} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()

cmake_minimum_required(VERSION 3.25)
project(magbrush VERSION 0.1.0 LANGUAGES C CXX)

# Release with -O3 unless told otherwise; benchmarks and users get the fast build by default.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MAGBRUSH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MAGBRUSH_BUILD_TESTS "Build the test suite" ON)
option(MAGBRUSH_NATIVE "Tune for the build machine (-march=native)" OFF)
option(MAGBRUSH_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
# g++ 12 warns on designated initializers that leave members to their default initializers
# (Where{.pointer = p}); that is the intended use, so this one warning is off.
add_compile_options(-Wno-missing-field-initializers)
if(MAGBRUSH_NATIVE)
  add_compile_options(-march=native)
endif()
if(MAGBRUSH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

# Version and git revision, regenerated at every build so `magbrush --version` never lies.
add_custom_target(magbrush_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/build_info.cc
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/build_info.cc)

add_subdirectory(engine)
add_subdirectory(jobs)
add_subdirectory(server)
if(MAGBRUSH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MAGBRUSH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

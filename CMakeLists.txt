cmake_minimum_required(VERSION 3.18)

project(vdb_particle_iso
  VERSION 0.1.0
  DESCRIPTION "Curvature-adaptive isosurface meshes from OpenVDB volumes with a particle system (Crossno & Angel 1997)"
  LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(Dependencies)   # OpenVDB, TBB, CLI11, ... (Debian packages only)
include(Warnings)       # vpi_set_warnings(target)
include(Sanitizers)     # VPI_SANITIZE=address,undefined

option(VPI_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VPI_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

add_subdirectory(src)
add_subdirectory(tools)

if(VPI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(VPI_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

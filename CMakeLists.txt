cmake_minimum_required(VERSION 3.18)

project(vdb_particle_iso
  VERSION 0.1.0
  DESCRIPTION "Curvature-adaptive isosurface meshes from OpenVDB volumes with a particle system (Crossno & Angel 1997)"
  LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Built on its own, everything; under add_subdirectory, the libraries only by default.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(VPI_TOP_LEVEL ON)
else()
  set(VPI_TOP_LEVEL OFF)
endif()
option(VPI_BUILD_TOOLS "Build the command-line tools" ${VPI_TOP_LEVEL})
option(VPI_BUILD_TESTS "Build the GoogleTest suite (needs the tools)" ${VPI_TOP_LEVEL})
option(VPI_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${VPI_TOP_LEVEL})
option(VPI_BUILD_PYTHON "Build the Python module (pybind11, NumPy)" ${VPI_TOP_LEVEL})
if((VPI_BUILD_TESTS OR VPI_BUILD_BENCHMARKS) AND NOT VPI_BUILD_TOOLS)
  message(FATAL_ERROR "VPI_BUILD_TESTS and VPI_BUILD_BENCHMARKS need VPI_BUILD_TOOLS=ON")
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(Dependencies)   # OpenVDB, TBB; CLI11, ... for the tools (Debian packages only)
include(Warnings)       # vpi_set_warnings(target)
include(Sanitizers)     # VPI_SANITIZE=address,undefined

add_subdirectory(src)
if(VPI_BUILD_PYTHON)
  add_subdirectory(src/python)
endif()
if(VPI_BUILD_TOOLS)
  add_subdirectory(tools)
endif()

if(VPI_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(VPI_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The Python module vdb_particle_iso (pybind11-dev, python3-numpy; python3-openvdb and
# libboost-python-dev to take pyopenvdb grids without a copy).

# Debian's interpreter (it has numpy and pyopenvdb) rather than whichever comes first on PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
set(VPI_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)   # runs the tests

# pyopenvdb is a Boost.Python module: its grids are read through Boost.Python's converters,
# from the same libopenvdb.
set(VPI_BOOST_PYTHON python${Python3_VERSION_MAJOR}${Python3_VERSION_MINOR})
find_package(Boost CONFIG QUIET COMPONENTS ${VPI_BOOST_PYTHON})
if(TARGET Boost::${VPI_BOOST_PYTHON})
  set(VPI_PYOPENVDB ON)
else()
  set(VPI_PYOPENVDB OFF)
  message(STATUS "vdb_particle_iso: Boost.Python not found; the Python module takes no pyopenvdb grids")
endif()

# NO_EXTRAS: no link-time optimisation (it re-reads OpenVDB's headers and warns about them at
# link time); the static core is what runs.
pybind11_add_module(vpi_python NO_EXTRAS module.cpp pyopenvdb_grid.cpp)
set_target_properties(vpi_python PROPERTIES OUTPUT_NAME vdb_particle_iso)
target_link_libraries(vpi_python PRIVATE vdb_particle_iso::core)
# Only PyInit_vdb_particle_iso is exported. The OpenVDB templates the module instantiates
# would otherwise be exported too and, the module being first in its load group, take the
# place of libopenvdb's own copies (openvdb::initialize() then crashed in std::call_once).
target_link_options(vpi_python PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map")
set_property(TARGET vpi_python APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
if(VPI_PYOPENVDB)
  target_link_libraries(vpi_python PRIVATE Boost::${VPI_BOOST_PYTHON})
  target_compile_definitions(vpi_python PRIVATE VPI_PYOPENVDB=1)
endif()
vpi_set_warnings(vpi_python)

set(VPI_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where the Python module is installed, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS vpi_python LIBRARY DESTINATION ${VPI_PYTHON_INSTALL_DIR})

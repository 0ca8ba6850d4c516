# OpenVDB ships a find module (FindOpenVDB.cmake), not a package config. Use the one on the
# caller's CMAKE_MODULE_PATH or OpenVDB_DIR when there is one; else look where distributions
# install it (Debian: <prefix>/lib/<multiarch>/cmake/OpenVDB).
include_guard(GLOBAL)
if(OpenVDB_DIR)
  list(APPEND CMAKE_MODULE_PATH "${OpenVDB_DIR}")
endif()
set(_vpi_have_module FALSE)
foreach(_dir IN LISTS CMAKE_MODULE_PATH)
  if(EXISTS "${_dir}/FindOpenVDB.cmake")
    set(_vpi_have_module TRUE)
  endif()
endforeach()
if(NOT _vpi_have_module)
  find_path(VPI_OPENVDB_MODULE_DIR FindOpenVDB.cmake
            PATH_SUFFIXES lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB lib/cmake/OpenVDB
                          lib64/cmake/OpenVDB)
  if(VPI_OPENVDB_MODULE_DIR)
    list(APPEND CMAKE_MODULE_PATH "${VPI_OPENVDB_MODULE_DIR}")
  endif()
endif()
unset(_vpi_have_module)

# All dependencies are Debian 12 packages; nothing is downloaded at build time.
include(vpiFindOpenVDB)   # OpenVDB's find module: CMAKE_MODULE_PATH, OpenVDB_DIR or Debian's

# The library.
find_package(OpenVDB 10 REQUIRED COMPONENTS openvdb)   # libopenvdb-dev
find_package(TBB REQUIRED COMPONENTS tbb)              # libtbb-dev
find_package(Threads REQUIRED)

# The tools and their private libraries (report, preview, samples).
if(VPI_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)                         # libcli11-dev
  find_package(nlohmann_json 3 REQUIRED)               # nlohmann-json3-dev
  find_package(PNG REQUIRED)                           # libpng-dev
  find_package(ZLIB REQUIRED)                          # zlib1g-dev
endif()

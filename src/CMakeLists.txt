# The library, one folder per stage of the method (README, "Code map"). The installed headers
# are in include/vdb_particle_iso/; the headers next to the sources are internal.
include(GNUInstallDirs)
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in
               ${PROJECT_BINARY_DIR}/include/vdb_particle_iso/version.h @ONLY)

# vdb_particle_iso::core: volume in, mesh out. Needs OpenVDB and TBB only.
add_library(vdb_particle_iso_core STATIC
  # field: the volume, its sampled field and the seeds on its isosurface
  field/volume.cpp
  field/vdb_file_check.cpp
  field/field.cpp
  field/seeding.cpp
  field/sample_grids.cpp
  field/warm_start.cpp
  # particles: the particle system (paper, sections 3-6)
  particles/particle_settings.cpp
  particles/neighbor_web.cpp
  particles/repulsion.cpp
  particles/curvature.cpp
  particles/population.cpp
  particles/integrator.cpp
  particles/particle_system.cpp
  # budget: a vertex count by the level of detail (section 8)
  budget/vertex_budget.cpp
  # triangulate: the neighbor web to a mesh (section 7)
  triangulate/triangulate.cpp
  triangulate/triangulate_front.cpp
  triangulate/triangulate_consensus.cpp
  triangulate/triangulate_repair.cpp
  # fit: vertices onto the isosurface
  fit/surface_fit.cpp
  # geometry: the triangle-triangle intersection test and its search over a mesh
  geometry/triangle_intersection.cpp
  # analysis: topology, quality and the output contract
  analysis/mesh_analysis.cpp
  analysis/quality_report.cpp
  analysis/self_check.cpp
  # extract: the whole method in one call
  extract/progress.cpp
  extract/extract.cpp
)
add_library(vdb_particle_iso::core ALIAS vdb_particle_iso_core)
set_target_properties(vdb_particle_iso_core PROPERTIES EXPORT_NAME core POSITION_INDEPENDENT_CODE ON)
target_include_directories(vdb_particle_iso_core
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(vdb_particle_iso_core PUBLIC cxx_std_17)
target_link_libraries(vdb_particle_iso_core PUBLIC OpenVDB::openvdb TBB::tbb)
vpi_set_warnings(vdb_particle_iso_core)

# vdb_particle_iso::io: meshes (PLY, OBJ, STL) and particles (VDB points) to and from files,
# written atomically; meshes turned into level sets.
add_library(vdb_particle_iso_io STATIC
  io/atomic_file.cpp
  io/mesh_io.cpp
  io/mesh_to_volume.cpp
  io/point_io.cpp
)
add_library(vdb_particle_iso::io ALIAS vdb_particle_iso_io)
set_target_properties(vdb_particle_iso_io PROPERTIES EXPORT_NAME io POSITION_INDEPENDENT_CODE ON)
target_include_directories(vdb_particle_iso_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vdb_particle_iso_io PUBLIC vdb_particle_iso_core)
vpi_set_warnings(vdb_particle_iso_io)

if(VPI_BUILD_TOOLS)
  # Private to the tools, tests and benchmarks (not installed); their headers are included as
  # "analysis/report_json.h", "preview/preview.h", "samples/samples.h" and the internal headers
  # of the stages, which tests reach through vpi_internal.
  add_library(vpi_internal INTERFACE)
  target_include_directories(vpi_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(vpi_internal INTERFACE vdb_particle_iso_core)

  # The quality report and the self-check as JSON (nlohmann-json3-dev).
  add_library(vpi_report STATIC analysis/report_json.cpp)
  target_link_libraries(vpi_report PUBLIC vpi_internal PRIVATE nlohmann_json::nlohmann_json)
  vpi_set_warnings(vpi_report)

  # The preview pictures (libpng-dev).
  add_library(vpi_preview STATIC preview/preview.cpp)
  target_link_libraries(vpi_preview PUBLIC vpi_internal PRIVATE PNG::PNG)
  vpi_set_warnings(vpi_preview)

  # The sample volumes and the real model (zlib1g-dev: the model is read from a .tar.gz).
  add_library(vpi_samples STATIC samples/samples.cpp)
  target_link_libraries(vpi_samples PUBLIC vpi_internal vdb_particle_iso_io PRIVATE ZLIB::ZLIB)
  vpi_set_warnings(vpi_samples)
endif()

# Installed: the two libraries, the public headers and a CMake package,
# find_package(vdb_particle_iso CONFIG) giving vdb_particle_iso::core and vdb_particle_iso::io.
include(CMakePackageConfigHelpers)
install(TARGETS vdb_particle_iso_core vdb_particle_iso_io EXPORT vdb_particle_isoTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/vdb_particle_iso
                  ${PROJECT_BINARY_DIR}/include/vdb_particle_iso
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(VPI_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vdb_particle_iso)
install(EXPORT vdb_particle_isoTargets NAMESPACE vdb_particle_iso:: DESTINATION ${VPI_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/vdb_particle_isoConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/vdb_particle_isoConfig.cmake
                              INSTALL_DESTINATION ${VPI_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/vdb_particle_isoConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/vdb_particle_isoConfig.cmake
              ${PROJECT_BINARY_DIR}/vdb_particle_isoConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/vpiFindOpenVDB.cmake
        DESTINATION ${VPI_CMAKE_DIR})

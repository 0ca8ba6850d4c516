# The library: one stage of the method per module (see README, "Code map").
add_library(vdb_particle_iso_core STATIC
  vdb_particle_iso/progress.cpp
  vdb_particle_iso/volume.cpp
  vdb_particle_iso/vdb_file_check.cpp
  vdb_particle_iso/field.cpp
  vdb_particle_iso/seeding.cpp
  vdb_particle_iso/particle_settings.cpp
  vdb_particle_iso/neighbor_web.cpp
  vdb_particle_iso/repulsion.cpp
  vdb_particle_iso/curvature.cpp
  vdb_particle_iso/population.cpp
  vdb_particle_iso/integrator.cpp
  vdb_particle_iso/particle_system.cpp
  vdb_particle_iso/vertex_budget.cpp
  vdb_particle_iso/triangulate.cpp
  vdb_particle_iso/triangulate_front.cpp
  vdb_particle_iso/triangulate_consensus.cpp
  vdb_particle_iso/triangulate_repair.cpp
  vdb_particle_iso/surface_fit.cpp
  vdb_particle_iso/atomic_file.cpp
  vdb_particle_iso/mesh_io.cpp
  vdb_particle_iso/point_io.cpp
  vdb_particle_iso/extract.cpp
  vdb_particle_iso/samples.cpp
  vdb_particle_iso/mesh_to_volume.cpp
  vdb_particle_iso/mesh_analysis.cpp
  vdb_particle_iso/quality_report.cpp
  vdb_particle_iso/self_check.cpp
  vdb_particle_iso/preview.cpp
)
add_library(vdb_particle_iso::core ALIAS vdb_particle_iso_core)

target_include_directories(vdb_particle_iso_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(vdb_particle_iso_core PUBLIC cxx_std_17)
find_package(ZLIB REQUIRED)   # zlib1g-dev: samples.cpp reads the real model from a .tar.gz
find_package(PNG REQUIRED)    # libpng-dev: preview.cpp writes the preview pictures
target_link_libraries(vdb_particle_iso_core
  PUBLIC OpenVDB::openvdb TBB::tbb
  PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB PNG::PNG)
set_target_properties(vdb_particle_iso_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
vpi_set_warnings(vdb_particle_iso_core)

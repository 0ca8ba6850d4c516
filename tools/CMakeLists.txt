# vdb_particle_iso_samples OUTDIR: writes the bundled sample volumes (samples/README.md).
add_executable(vdb_particle_iso_samples make_samples.cpp)
target_link_libraries(vdb_particle_iso_samples PRIVATE vdb_particle_iso::io vpi_samples CLI11::CLI11)
vpi_set_warnings(vdb_particle_iso_samples)
# Frame patterns, frame lists and frames run a few at a time: the command's batches.
add_library(vpi_frames STATIC frame_sequence.cpp frame_batch.cpp)
target_include_directories(vpi_frames PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vpi_frames PUBLIC vdb_particle_iso_core)
vpi_set_warnings(vpi_frames)
add_executable(vdb_particle_iso vdb_particle_iso.cpp)
target_link_libraries(vdb_particle_iso PRIVATE vdb_particle_iso::io vpi_report vpi_preview vpi_frames
                                               CLI11::CLI11 nlohmann_json::nlohmann_json)
vpi_set_warnings(vdb_particle_iso)
# vdb_mesh_report MESH VOLUME.vdb: judges any mesh against the volume (quality_report.h).
add_executable(vdb_mesh_report vdb_mesh_report.cpp)
target_link_libraries(vdb_mesh_report PRIVATE vdb_particle_iso::io vpi_report vpi_preview CLI11::CLI11)
vpi_set_warnings(vdb_mesh_report)
# vdb_iso_compare: ours against OpenVDB volumeToMesh and marching cubes + CGAL quadric decimation
# at the same vertex count, and flying edges + VTK quadric decimation when VTK is found.
# Optional: CGAL (libcgal-dev) and VTK (libvtk9-dev) are dependencies of this tool only, never
# of the core library.
find_package(CGAL QUIET)
find_package(Eigen3 3.1.0 QUIET)   # libeigen3-dev: CGAL's Garland-Heckbert policies need it
if(CGAL_FOUND AND Eigen3_FOUND)
  include(CGAL_Eigen3_support)
  # VTK's config loads TBB's own config, which refuses to run when OpenVDB's find module has
  # defined TBB::tbb alone; the targets it would add besides are ones nothing here links.
  if(TARGET TBB::tbb)
    foreach(tbbTarget tbbmalloc tbbmalloc_proxy tbbbind_2_5)
      if(NOT TARGET TBB::${tbbTarget})
        add_library(TBB::${tbbTarget} INTERFACE IMPORTED)
      endif()
    endforeach()
  endif()
  # vtkFlyingEdges3D and vtkQuadricDecimation are in FiltersCore, vtkImageData in CommonDataModel.
  find_package(VTK 9 QUIET COMPONENTS CommonCore CommonDataModel FiltersCore)
  add_library(vpi_compare STATIC compare/peers.cpp compare/decimate.cpp compare/comparison.cpp compare/table.cpp)
  target_include_directories(vpi_compare PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(vpi_compare PUBLIC vdb_particle_iso::io vpi_report nlohmann_json::nlohmann_json
                                     PRIVATE CGAL::CGAL CGAL::Eigen3_support)
  if(VTK_FOUND)
    target_sources(vpi_compare PRIVATE compare/vtk_peer.cpp)
    target_compile_definitions(vpi_compare PUBLIC VPI_HAVE_VTK)
    target_link_libraries(vpi_compare PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::FiltersCore)
    message(STATUS "VTK ${VTK_VERSION} found: vdb_iso_compare has the flying edges + VTK decimation peer")
  else()
    message(STATUS "VTK 9 not found (Debian package libvtk9-dev): vdb_iso_compare is built without "
                   "the flying edges + VTK decimation peer")
  endif()
  vpi_set_warnings(vpi_compare)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")   # Eigen's own headers trip -Wmaybe-uninitialized
    set_source_files_properties(compare/decimate.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
  endif()
  add_executable(vdb_iso_compare vdb_iso_compare.cpp)
  target_link_libraries(vdb_iso_compare PRIVATE vpi_compare CLI11::CLI11)
  vpi_set_warnings(vdb_iso_compare)
else()
  message(STATUS "CGAL or Eigen not found (Debian packages libcgal-dev, libeigen3-dev): vdb_iso_compare and test_peers are not built")
endif()
# tools/contract_sweep: the sweeps' input makers.
add_subdirectory(contract_sweep)
# tools/fuzz: corrupt and hostile .vdb files through loadVolume + extractIsosurface.
add_subdirectory(fuzz)

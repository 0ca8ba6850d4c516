# vdb_fuzz SAMPLE.vdb...: corrupt and hostile files through the library (README.md here).
add_executable(vdb_fuzz vdb_fuzz.cpp)
target_include_directories(vdb_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)   # cli_common.h
target_link_libraries(vdb_fuzz PRIVATE vdb_particle_iso::core CLI11::CLI11)
vpi_set_warnings(vdb_fuzz)

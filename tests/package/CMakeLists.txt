# A project that uses the installed package, as a pipeline's would (run by consumer.cmake).
cmake_minimum_required(VERSION 3.18)
project(vpi_consumer LANGUAGES CXX)
find_package(vdb_particle_iso CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE vdb_particle_iso::core vdb_particle_iso::io)

# make_extra IN_DIR: the masks, labels and class-less grids of the contract sweep (make_inputs.sh).
add_executable(make_extra make_extra.cpp)
target_link_libraries(make_extra PRIVATE vpi_samples)
vpi_set_warnings(make_extra)
# make_real IN_DIR MESH...: real meshes turned into level sets (make_real.sh); needs vpi_compare.
if(TARGET vpi_compare)
  add_executable(make_real make_real.cpp)
  target_link_libraries(make_real PRIVATE vpi_compare vpi_samples)
  vpi_set_warnings(make_real)
endif()

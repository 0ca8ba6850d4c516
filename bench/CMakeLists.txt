# Google Benchmark programs (libbenchmark-dev). Timings live here, never in the unit tests.
find_package(benchmark REQUIRED)

add_executable(bench_mesh_analysis bench_mesh_analysis.cpp)
target_link_libraries(bench_mesh_analysis PRIVATE vpi_samples benchmark::benchmark)
vpi_set_warnings(bench_mesh_analysis)

add_executable(bench_triangulate bench_triangulate.cpp)
target_link_libraries(bench_triangulate PRIVATE vpi_samples benchmark::benchmark)
vpi_set_warnings(bench_triangulate)

add_executable(bench_particles bench_particles.cpp)
target_link_libraries(bench_particles PRIVATE vpi_samples benchmark::benchmark)
vpi_set_warnings(bench_particles)

add_executable(bench_cancel bench_cancel.cpp)
target_link_libraries(bench_cancel PRIVATE vpi_samples benchmark::benchmark)
vpi_set_warnings(bench_cancel)

# Throughput of one DEM time step (Google Benchmark) and the benchmark-system builder that the
# step benchmark and the LAMMPS comparison (bench/peer/) share. Run:
#   <build>/bench_dem_step                      all cases (≈ 1–2 minutes)
#   <build>/bench_dem_step --figures            packing fraction, contacts, time step per N
add_library(shakedown_bench_system STATIC bench_system.cpp)
add_library(shakedown::bench_system ALIAS shakedown_bench_system)
target_link_libraries(shakedown_bench_system PUBLIC shakedown::dem)
# Prepared tiles are cached here (seconds per normal law on the first run).
target_compile_definitions(shakedown_bench_system PRIVATE
  SHAKEDOWN_BENCH_CACHE_DIR="${PROJECT_BINARY_DIR}/bench_cache")

add_executable(bench_dem_step bench_dem_step.cpp)
target_link_libraries(bench_dem_step PRIVATE shakedown::bench_system benchmark::benchmark fmt::fmt)

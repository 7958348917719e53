# Cost of each output option of a scene against the step alone (bench/peer/README.md). Run:
#   <build>/bench_options examples/quasistatic_biaxial.toml --cycles 3 [--threads 2]
add_executable(bench_options bench_options.cpp)
target_link_libraries(bench_options PRIVATE shakedown::dem CLI11::CLI11 fmt::fmt)
target_compile_definitions(bench_options PRIVATE
  SHAKEDOWN_BENCH_CACHE_DIR="${PROJECT_BINARY_DIR}/bench_cache")

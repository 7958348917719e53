# Speed of the nested-surface model's integrators on the DEM path (Google Benchmark). Run:
#   <build>/bench_model_cycles
add_executable(bench_model_cycles bench_model_cycles.cpp)
target_link_libraries(bench_model_cycles PRIVATE shakedown::plasticity benchmark::benchmark)
target_compile_definitions(bench_model_cycles PRIVATE
  SHAKEDOWN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

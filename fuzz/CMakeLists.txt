# libFuzzer harnesses for the input parsers (scripts/fuzz.sh). Built only with Clang and
# -DSHAKEDOWN_FUZZ=ON (preset `fuzz`), which instruments the whole build for coverage and
# with AddressSanitizer + UndefinedBehaviorSanitizer. Each harness feeds the bytes to one
# parser; a shakedown::Error is the expected answer to bad input, anything else (a crash,
# a sanitizer report, another exception, a broken round trip) is a finding.
function(shakedown_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

shakedown_add_fuzzer(fuzz_scene SOURCES fuzz_scene.cpp LIBS shakedown::dem)
shakedown_add_fuzzer(fuzz_model SOURCES fuzz_model.cpp LIBS shakedown::plasticity)
shakedown_add_fuzzer(fuzz_path SOURCES fuzz_path.cpp LIBS shakedown::plasticity)
# Relative file names in a path resolve in examples/ (strain_cycles.csv; the DEM seed names
# ../fuzz/corpus/run_file/tiny_run.h5).
target_compile_definitions(fuzz_path PRIVATE SHAKEDOWN_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
shakedown_add_fuzzer(fuzz_fit_file SOURCES fuzz_fit_file.cpp LIBS shakedown::calibration)
shakedown_add_fuzzer(fuzz_run_file SOURCES fuzz_run_file.cpp LIBS shakedown::calibration)

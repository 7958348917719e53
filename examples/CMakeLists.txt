# Every example scene runs in ctest as a smoke test, shortened with --set where the
# example itself is long (the paper scene runs 2 cycles here instead of 1000).
add_test(NAME example_quick_biaxial
         COMMAND shakedown dem run ${CMAKE_CURRENT_SOURCE_DIR}/quick_biaxial.toml
                 -o ${PROJECT_BINARY_DIR}/example_quick_biaxial.h5 --csv -q)
add_test(NAME example_paper_biaxial_short
         COMMAND shakedown dem run ${CMAKE_CURRENT_SOURCE_DIR}/paper_biaxial.toml
                 --set loading.cycles=2 -o ${PROJECT_BINARY_DIR}/example_paper_biaxial.h5 -q)
set_tests_properties(example_quick_biaxial example_paper_biaxial_short PROPERTIES TIMEOUT 900)

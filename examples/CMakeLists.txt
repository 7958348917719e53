# Every example scene runs in ctest as a smoke test, shortened with --set where the
# example itself is long (the paper scene runs 2 cycles here instead of 1000).

# A report folder replaces only a report of its kind (its .shakedown-report marker): the
# tests' own report folders, left in a build tree by a version that wrote no marker, are
# removed when the tree is configured, so those tests write them afresh.
foreach(folder example_model_accuracy example_demo_quick paraview_run_paraview)
  if(IS_DIRECTORY "${PROJECT_BINARY_DIR}/${folder}"
     AND NOT EXISTS "${PROJECT_BINARY_DIR}/${folder}/.shakedown-report")
    file(REMOVE_RECURSE "${PROJECT_BINARY_DIR}/${folder}")
  endif()
endforeach()
add_test(NAME example_quick_biaxial
         COMMAND shakedown dem run ${CMAKE_CURRENT_SOURCE_DIR}/quick_biaxial.toml
                 -o ${PROJECT_BINARY_DIR}/example_quick_biaxial.h5 --csv -q)
add_test(NAME example_paper_biaxial_short
         COMMAND shakedown dem run ${CMAKE_CURRENT_SOURCE_DIR}/paper_biaxial.toml
                 --set loading.cycles=2 -o ${PROJECT_BINARY_DIR}/example_paper_biaxial.h5 -q)
add_test(NAME example_quick_quasistatic
         COMMAND shakedown dem run ${CMAKE_CURRENT_SOURCE_DIR}/quick_quasistatic.toml
                 -o ${PROJECT_BINARY_DIR}/example_quick_quasistatic.h5 --csv -q)
add_test(NAME example_quasistatic_biaxial_short
         COMMAND shakedown dem run ${CMAKE_CURRENT_SOURCE_DIR}/quasistatic_biaxial.toml
                 --set loading.cycles=1 -o ${PROJECT_BINARY_DIR}/example_quasistatic_biaxial.h5 -q)
set_tests_properties(example_quick_biaxial example_paper_biaxial_short example_quick_quasistatic
                     example_quasistatic_biaxial_short PROPERTIES TIMEOUT 900)
# The two longest (16 and 20 s under ASan) are left out of the sanitizer suite (label
# long_example): they run the same code as example_quick_biaxial and example_quick_quasistatic
# on more disks and steps.
set_tests_properties(example_paper_biaxial_short example_quasistatic_biaxial_short PROPERTIES
                     LABELS long_example)

# The nested-surface model: 50 cycles of the DEM path, and the accuracy study's quick form.
add_test(NAME example_model_run
         COMMAND shakedown model run ${CMAKE_CURRENT_SOURCE_DIR}/model_10_surfaces.toml
                 --amplitude 0.1 --cycles 50 -o ${PROJECT_BINARY_DIR}/example_model_run.h5 --csv -q)
add_test(NAME example_model_accuracy_quick
         COMMAND shakedown model accuracy ${CMAKE_CURRENT_SOURCE_DIR}/model_10_surfaces.toml
                 --amplitude 0.1 --quick -o ${PROJECT_BINARY_DIR}/example_model_accuracy)
add_test(NAME example_model_strain_path
         COMMAND shakedown model run ${CMAKE_CURRENT_SOURCE_DIR}/iwan_3_surfaces.toml
                 --path ${CMAKE_CURRENT_SOURCE_DIR}/strain_cycles.toml
                 -o ${PROJECT_BINARY_DIR}/example_model_strain_path.h5 -q)

# The main job's quick form: prepare, sweep, fit, limits, report (30 s on 2 cores). Label
# main_job: the sanitizer preset leaves it out (75 s under ASan; test_pipeline_demo runs
# the same chain in-process on a tiny ensemble there).
add_test(NAME example_demo_quick
         COMMAND shakedown calibrate --quick --settings ${CMAKE_CURRENT_SOURCE_DIR}/demo.toml
                 -o ${PROJECT_BINARY_DIR}/example_demo_quick -q)
set_tests_properties(example_demo_quick PROPERTIES TIMEOUT 600 LABELS main_job
                     FIXTURES_SETUP demo_quick)
# Its report: complete, answering first, and not blank in headless Chromium (CI's check of
# the main job).
add_test(NAME example_demo_quick_report
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/check_report.py
                 --screenshot ${PROJECT_BINARY_DIR}/example_demo_quick.png
                 ${PROJECT_BINARY_DIR}/example_demo_quick)
set_tests_properties(example_demo_quick_report PROPERTIES TIMEOUT 300 LABELS main_job
                     FIXTURES_REQUIRED demo_quick)

# Plotting a run and its report with h5py, json and matplotlib (Agg, headless): a run of
# the main job's quick form and its report.
add_test(NAME example_plot_run
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/plot_run.py
                 ${PROJECT_BINARY_DIR}/example_demo_quick/dem/seed_1/dem_amp_0.1.h5
                 ${PROJECT_BINARY_DIR}/example_demo_quick/report.json
                 -o ${PROJECT_BINARY_DIR}/example_plot_run.png)
set_tests_properties(example_plot_run PROPERTIES TIMEOUT 120 LABELS main_job
                     FIXTURES_REQUIRED demo_quick
                     PASS_REGULAR_EXPRESSION "plot_run: wrote [^ ]+example_plot_run.png \\([0-9]+ cycles, [0-9]+ points")

# The optional terms of the model (recall fading, densification; exact): 20 cycles.
add_test(NAME example_model_post_compaction
         COMMAND shakedown model run ${CMAKE_CURRENT_SOURCE_DIR}/model_post_compaction.toml
                 --amplitude 0.1 --cycles 20 -o ${PROJECT_BINARY_DIR}/example_model_post_compaction.h5 -q)

# The job-array sweep outside Slurm: three shards one after the other, then the merge
# (two samples of the quick scene × two amplitudes × 2 cycles).
add_test(NAME example_sweep_array
         COMMAND bash -c "rm -rf \"$OUT\" && bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep_array.sbatch")
set_tests_properties(example_sweep_array PROPERTIES TIMEOUT 300 ENVIRONMENT
  "SHAKEDOWN=$<TARGET_FILE:shakedown>;SCENE=${CMAKE_CURRENT_SOURCE_DIR}/quick_biaxial.toml;SWEEP_ARGS=--seeds 1-2 --amplitudes 0.1,0.3 --set loading.cycles=2;OUT=${PROJECT_BINARY_DIR}/example_sweep_array;SHARDS=3")

# The regime map of a small ensemble and of a model from Python (examples/python/): two
# samples of the quick scene × three amplitudes × 6 cycles, and the ten-surface model.
if(SHAKEDOWN_BUILD_PYTHON)
  add_test(NAME example_python_regime_map
           COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/regime_map.py
                   -o ${PROJECT_BINARY_DIR}/example_python_regime_map.png)
  set_tests_properties(example_python_regime_map PROPERTIES TIMEOUT 300 LABELS python
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;OMP_NUM_THREADS=1"
    PASS_REGULAR_EXPRESSION "regime_map: wrote [^ ]+example_python_regime_map.png \\(3 amplitudes × 2 samples; DEM regimes: [a-z ,]+; model at 30 amplitudes\\)")
endif()

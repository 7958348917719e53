# The Python module's tests: pytest (Debian's python3-pytest) under Debian's interpreter, one
# ctest test per file, each in a folder of its own with the build's module on PYTHONPATH and
# the build's program beside it (messages are compared with the command line's).
foreach(name inputs model dem fit)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/${name})
  file(MAKE_DIRECTORY ${work})
  add_test(NAME python_${name}
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${work}/tmp ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
           WORKING_DIRECTORY ${work})
  set_tests_properties(python_${name} PROPERTIES TIMEOUT 300 LABELS python ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SHAKEDOWN_PROGRAM=$<TARGET_FILE:shakedown>;OMP_NUM_THREADS=1")
endforeach()

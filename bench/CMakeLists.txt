# Benchmarks: off by default (SHAKEDOWN_BUILD_BENCHMARKS, preset "bench"); tests never time.
add_subdirectory(step)
add_subdirectory(peer)
add_subdirectory(accuracy)
add_subdirectory(plasticity)
add_subdirectory(options)

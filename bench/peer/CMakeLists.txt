# Our side of the LAMMPS comparison: writes the shared packing as a LAMMPS data file and times
# the same run (run_peer.sh drives both codes; README.md says what is compared and how).
add_executable(shakedown_peer_run shakedown_peer_run.cpp)
target_link_libraries(shakedown_peer_run PRIVATE shakedown::bench_system CLI11::CLI11 fmt::fmt)

# bench/stress.cmake — settee-stress, the runtime's stress tester (bench/settee_stress.cpp), its
# short ctest, and the smoke ctest of `settee-bench graph`. Included by bench/CMakeLists.txt after
# CLI11 was found and the settee-bench target exists.
#
#   build/bin/settee-stress --seconds S [--seed X] [--threads T] [--iterations N]
#
# The ctest runs it for 20 s with a fresh random seed each time (the seed is printed first, and a
# failure prints the seed that rebuilds the failing graph); longer runs are for by hand.
if(NOT TARGET settee::runtime)
  message(STATUS "settee-stress: needs settee::runtime; not building it")
  return()
endif()

add_executable(settee-stress "${CMAKE_CURRENT_LIST_DIR}/settee_stress.cpp")
target_link_libraries(settee-stress PRIVATE settee::runtime settee::scheduler CLI11::CLI11)
if(COMMAND settee_target_defaults)
  settee_target_defaults(settee-stress)  # C++20, warnings, SETTEE_SANITIZE
else()
  target_compile_features(settee-stress PRIVATE cxx_std_20)
endif()

if(SETTEE_BUILD_TESTS)
  add_test(NAME settee-stress-short COMMAND settee-stress --seconds 20)
  set_tests_properties(settee-stress-short PROPERTIES LABELS "stress-short" TIMEOUT 120)
endif()

# The graph subcommand's smoke run (it lives here, beside the other runtime-level check): every
# shape at a few hundred tasks on every runtime and strategy at 1, 2 and 4 threads, each replay
# validated (exactly once, after its predecessors); a wrong result aborts settee-bench.
if(SETTEE_BUILD_TESTS)
  add_test(NAME settee-bench-graph-smoke
           COMMAND settee-bench graph --tasks 300 --min-tasks-per-rep 300 --reps 1 --threads 1,2,4 --json
                   --budget 0)
  set_tests_properties(settee-bench-graph-smoke PROPERTIES LABELS "bench" TIMEOUT 120)
endif()

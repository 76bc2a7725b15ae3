# bench/CMakeLists.txt — settee-bench, one executable for every benchmark subcommand.
#
# Sources are globbed (CONFIGURE_DEPENDS), so a new bench/*.cpp is picked up by the next build
# without editing this file. Optional subcommands are compiled in when their file exists:
#   bench/graph_main.cpp   -> SETTEE_BENCH_HAS_GRAPH  (register_graph, `settee-bench graph`)
#   bench/fiber_switch.cpp -> SETTEE_BENCH_HAS_FIBER  (register_fiber, `settee-bench fiber`)
# `settee-bench embed` (bench/embed_main.cpp) needs the runtime: SETTEE_BENCH_HAS_RUNTIME.
# Peers are optional too: without oneTBB or OpenMP the bench still builds and runs the others.

find_package(CLI11 CONFIG QUIET)
find_package(nlohmann_json 3 CONFIG QUIET)
if(NOT CLI11_FOUND OR NOT nlohmann_json_FOUND)
  message(WARNING "settee-bench needs CLI11 and nlohmann_json (Debian: libcli11-dev "
                  "nlohmann-json3-dev; scripts/setup installs them); not building it")
  return()
endif()
find_package(TBB CONFIG QUIET)
find_package(OpenMP QUIET)

file(GLOB settee_bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
# settee_stress.cpp is its own program (settee-stress, bench/stress.cmake).
list(FILTER settee_bench_sources EXCLUDE REGEX "/settee_stress\\.cpp$")

# The fiber switch benchmark drives the scheduler's private FiberContext directly: it needs the
# header from scheduler/src and a scheduler built with a fiber backend (whose objects, with
# Boost.Context, come with settee::scheduler).
set(settee_bench_fiber OFF)
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/fiber_switch.cpp")
  get_target_property(settee_bench_scheduler_sources settee_scheduler SOURCES)
  if(settee_bench_scheduler_sources MATCHES "fiber_context_")
    set(settee_bench_fiber ON)
  else()
    message(STATUS "settee-bench: the scheduler has no fiber backend here, no `fiber` subcommand")
    list(FILTER settee_bench_sources EXCLUDE REGEX "/fiber_switch\\.cpp$")
  endif()
endif()

add_executable(settee-bench ${settee_bench_sources})
target_include_directories(settee-bench PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(settee-bench PRIVATE settee::scheduler CLI11::CLI11 nlohmann_json::nlohmann_json)
if(COMMAND settee_target_defaults)
  settee_target_defaults(settee-bench)  # C++20, warnings, SETTEE_SANITIZE
else()
  target_compile_features(settee-bench PRIVATE cxx_std_20)
endif()

if(TARGET settee::runtime)
  target_link_libraries(settee-bench PRIVATE settee::runtime)
  target_compile_definitions(settee-bench PRIVATE SETTEE_BENCH_HAS_RUNTIME)
endif()

# `settee-bench scene` (bench/scene_main.cpp, bench/plain_step.cpp) runs scene files.
if(TARGET settee::sim)
  target_link_libraries(settee-bench PRIVATE settee::sim)
  target_compile_definitions(settee-bench PRIVATE SETTEE_BENCH_HAS_SIM)
endif()

if(TBB_FOUND)
  target_link_libraries(settee-bench PRIVATE TBB::tbb)
  target_compile_definitions(settee-bench PRIVATE SETTEE_BENCH_HAS_TBB)
else()
  message(STATUS "settee-bench: oneTBB not found, its peer rows are left out")
endif()

if(OpenMP_CXX_FOUND)
  # Name the OpenMP runtime in the results: with g++ find_package(OpenMP) gives GCC's libgomp,
  # with clang LLVM's libomp.
  set(settee_bench_omp_impl "${OpenMP_CXX_LIB_NAMES}")
  if(settee_bench_omp_impl MATCHES "gomp")
    set(settee_bench_omp_impl "libgomp")
  elseif(settee_bench_omp_impl MATCHES "iomp")
    set(settee_bench_omp_impl "libiomp")
  elseif(settee_bench_omp_impl MATCHES "omp")
    set(settee_bench_omp_impl "libomp")
  endif()
  target_link_libraries(settee-bench PRIVATE OpenMP::OpenMP_CXX)
  target_compile_definitions(settee-bench PRIVATE SETTEE_BENCH_HAS_OMP
                                                  SETTEE_BENCH_OMP_IMPL="${settee_bench_omp_impl}")
else()
  message(STATUS "settee-bench: OpenMP not found, its peer rows are left out")
endif()

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/graph_main.cpp")
  target_compile_definitions(settee-bench PRIVATE SETTEE_BENCH_HAS_GRAPH)
endif()

# The deque benchmark also measures the pool's private asymmetric fence policy.
set_property(SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/deque_main.cpp" APPEND PROPERTY
             INCLUDE_DIRECTORIES "${PROJECT_SOURCE_DIR}/scheduler/src")

if(settee_bench_fiber)
  target_compile_definitions(settee-bench PRIVATE SETTEE_BENCH_HAS_FIBER)
  set_property(SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/fiber_switch.cpp" APPEND PROPERTY
               INCLUDE_DIRECTORIES "${PROJECT_SOURCE_DIR}/scheduler/src")
endif()

# Batched compiles (cmake/settee_unity.cmake): every file here includes CLI11 and nlohmann/json,
# about 8 s of compiler time per file before its own code, so a batch parses them once. Alone:
# the files with their own include folders, and plain_step.cpp, the plain-loop baseline of
# `settee-bench scene`, so that it is never inlined into the timed code that calls it (the
# runtime it is compared with is a library compiled file by file). The other baselines (serial
# loops, the peers' task bodies) sit in the file that times them, as before batching.
if(COMMAND settee_unity_sources)
  set(settee_bench_alone deque_main.cpp)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/plain_step.cpp")
    list(APPEND settee_bench_alone plain_step.cpp)
  endif()
  if(settee_bench_fiber)
    list(APPEND settee_bench_alone fiber_switch.cpp)
  endif()
  settee_unity_sources(settee-bench EXCLUDE ${settee_bench_alone})
endif()

# Smoke runs at tiny sizes: every subcommand still builds its rows and every row's result still
# matches the serial value (a mismatch aborts settee-bench, which fails the test). Timings are
# not looked at.
if(SETTEE_BUILD_TESTS)
  set(settee_bench_smoke_common --reps 1 --threads 1,2,4 --json --budget 0)
  add_test(NAME settee-bench-spawn-smoke COMMAND settee-bench spawn --fib-n 15 --skynet-depth 3
                                                 --flat-n 5000 --queens 7 ${settee_bench_smoke_common})
  add_test(NAME settee-bench-deque-smoke COMMAND settee-bench deque --items 20000 ${settee_bench_smoke_common})
  set(settee_bench_smoke_tests settee-bench-spawn-smoke settee-bench-deque-smoke)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    # Each CPU's checksum is checked against the calling thread's, per repetition.
    add_test(NAME settee-bench-cpus-smoke COMMAND settee-bench cpus --kib 4 --ms 1 --reps 2 --json)
    list(APPEND settee_bench_smoke_tests settee-bench-cpus-smoke)
  endif()
  if(TARGET settee::runtime)
    add_test(NAME settee-bench-embed-smoke COMMAND settee-bench embed --ranges 4 --items 1,100 --cost-ns 20
                                                   --frames 3 ${settee_bench_smoke_common})
    add_test(NAME settee-bench-loop-smoke COMMAND settee-bench loop --iterations 5 --n 256
                                                  ${settee_bench_smoke_common})
    list(APPEND settee_bench_smoke_tests settee-bench-embed-smoke settee-bench-loop-smoke)
  endif()
  if(TARGET settee::sim)
    add_test(NAME settee-bench-scene-smoke COMMAND settee-bench scene "${PROJECT_SOURCE_DIR}/scenes/many_cubes.scn"
                                                   --steps 2 --strategy ws,serial --graph-strategy fine,static
                                                   ${settee_bench_smoke_common})
    # The plain loop's FEM and its blocked springs (crossing springs at block size 1000), each
    # checked bit for bit against every runtime row.
    add_test(NAME settee-bench-scene-fem-smoke COMMAND settee-bench scene "${PROJECT_SOURCE_DIR}/scenes/fem_beam.scn"
                                                       --steps 2 --strategy ws,serial --graph-strategy fine,static
                                                       --block-size 32 ${settee_bench_smoke_common})
    add_test(NAME settee-bench-scene-cloth-smoke COMMAND settee-bench scene "${PROJECT_SOURCE_DIR}/scenes/cloth.scn"
                                                         --steps 1 --strategy ws,serial --graph-strategy fine,static
                                                         --block-size 1000 ${settee_bench_smoke_common})
    list(APPEND settee_bench_smoke_tests settee-bench-scene-smoke settee-bench-scene-fem-smoke
         settee-bench-scene-cloth-smoke)
  endif()
  if(settee_bench_fiber)
    add_test(NAME settee-bench-fiber-smoke COMMAND settee-bench fiber --switches 10000 --reps 1 --json)
    list(APPEND settee_bench_smoke_tests settee-bench-fiber-smoke)
  endif()
  set_tests_properties(${settee_bench_smoke_tests} PROPERTIES LABELS "bench" TIMEOUT 120)
endif()

# settee-stress: the runtime stress tester and its short ctest.
include("${CMAKE_CURRENT_SOURCE_DIR}/stress.cmake" OPTIONAL)

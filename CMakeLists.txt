# settee — deformable-object simulation on a task-graph runtime with its own work-stealing
# scheduler. Layers, lowest first: scheduler/ <- runtime/ <- sim/. This file only declares the
# project, its options and the install/export of the package; every layer owns its own targets.
cmake_minimum_required(VERSION 3.21)  # PROJECT_IS_TOP_LEVEL, presets v3

project(settee VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Task-graph runtime and work-stealing scheduler for deformable-object simulation")

# ---- options -----------------------------------------------------------------------------------
# Tests and benchmarks only when settee is the top-level project: an embedder's add_subdirectory
# builds the libraries and nothing else.
option(SETTEE_BUILD_TESTS "Build the Catch2 tests and register them with ctest" ${PROJECT_IS_TOP_LEVEL})
option(SETTEE_BUILD_BENCH "Build the benchmark drivers in bench/" ${PROJECT_IS_TOP_LEVEL})
option(SETTEE_WITH_HWLOC "Use hwloc for worker placement and locality-aware stealing (falls back without)" ON)
option(SETTEE_WITH_FIBERS "Fibers for suspending waits (Boost.Context on POSIX, Windows fibers on WIN32)" ON)
option(SETTEE_WERROR "Treat compiler warnings in settee's own targets as errors" OFF)
# Test builds only: every synchronisation point of the scheduler's protocols may yield, spin or
# sleep, drawn from a seed (scheduler/src/sync_point.cpp; the `perturb` preset, scripts/test).
option(SETTEE_PERTURB "Perturb the scheduler's synchronisation points at random (tests only)" OFF)
# Test builds only: the libFuzzer target of the scene reader (clang; the asan preset, whose
# `fuzz` build preset builds it). Coverage instrumentation goes on the code a scene reaches
# (the sim and runtime libraries, below), not on the scheduler or the tests.
option(SETTEE_FUZZ "Build the scene reader's libFuzzer target (clang; tests only)" OFF)
set(SETTEE_SANITIZE "" CACHE STRING "Sanitizers for settee's targets: '', 'thread', 'address,undefined'")
set_property(CACHE SETTEE_SANITIZE PROPERTY STRINGS "" "thread" "address" "undefined" "address,undefined")
# The instrumented libraries call libFuzzer's coverage callbacks, which a sanitizer runtime
# defines (empty) for every other executable of the build: without one, those would not link.
if(SETTEE_FUZZ AND (NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang" OR SETTEE_SANITIZE STREQUAL ""))
    message(FATAL_ERROR "SETTEE_FUZZ=ON needs clang and a sanitizer (SETTEE_SANITIZE, e.g. "
                        "'address,undefined'): configure with the asan preset")
endif()

# Compile through ccache when it is installed, in top-level builds only (an embedder chooses its
# own launcher): scripts/test configures six build trees from the same sources, and compiling is
# most of its time. An explicit CMAKE_CXX_COMPILER_LAUNCHER wins; -DSETTEE_CCACHE=OFF disables it.
option(SETTEE_CCACHE "Compile through ccache when installed (top-level builds)" ON)
if(PROJECT_IS_TOP_LEVEL AND SETTEE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
    find_program(SETTEE_CCACHE_PROGRAM ccache)
    if(SETTEE_CCACHE_PROGRAM)
        set(CMAKE_CXX_COMPILER_LAUNCHER "${SETTEE_CCACHE_PROGRAM}")
    endif()
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(settee_target_options)  # settee_target_defaults(<target>)
include(settee_unity)           # settee_unity_sources(<target>), SETTEE_UNITY_BUILD

# Programs land in one place (build/bin/settee-bench, build/bin/<tests>) whatever folder they are
# defined in. Only when top level: an embedder decides where its own binaries go.
if(PROJECT_IS_TOP_LEVEL)
    set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
endif()

# Threads is the one dependency every layer has; the layers find their private ones themselves.
set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)

# ---- layers ------------------------------------------------------------------------------------
add_subdirectory(scheduler)
foreach(layer IN ITEMS runtime sim)
    if(EXISTS "${PROJECT_SOURCE_DIR}/${layer}/CMakeLists.txt")
        add_subdirectory(${layer})
    endif()
endforeach()
if(SETTEE_FUZZ)
    # libFuzzer's coverage feedback (tests/fuzz): the scene reader and the components in the sim
    # library, and the runtime that compiles the scene's step graph. The scheduler and the test
    # executables stay uninstrumented, which keeps the asan tree's compiles and tests cheaper.
    foreach(target IN ITEMS settee_runtime settee_sim)
        if(TARGET ${target})
            target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
        endif()
    endforeach()
endif()

# Umbrella: settee::settee links every layer this build has.
add_library(settee_settee INTERFACE)
add_library(settee::settee ALIAS settee_settee)
set_target_properties(settee_settee PROPERTIES EXPORT_NAME settee)
foreach(layer IN ITEMS scheduler runtime sim)
    if(TARGET settee_${layer})
        target_link_libraries(settee_settee INTERFACE settee_${layer})
    endif()
endforeach()

if(SETTEE_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()

if(SETTEE_BUILD_BENCH AND EXISTS "${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt")
    add_subdirectory(bench)
endif()

# ---- install / export --------------------------------------------------------------------------
# The layers install their own targets into the export set `settee-targets` and their headers;
# cmake/settee_package.cmake adds the umbrella, the targets file, settee-config.cmake (which
# re-finds what the exported targets link) and the version file.
include(settee_package)
settee_install_package(EXPORT settee-targets LAYERS scheduler runtime sim)

# tests/install/ — a tiny project that uses settee the way an embedder does.
#
# Two ways in, chosen at configure time:
#   default                                  find_package(settee) against an installed prefix
#                                            (CMAKE_PREFIX_PATH=<prefix>)
#   -DSETTEE_CONSUMER_SOURCE_DIR=<checkout>  add_subdirectory of a settee source tree
# Either way the program links settee::scheduler (and, against a package that has it,
# settee::runtime) and checks results it computes through the executor seam. Run by the install.* ctests of
# tests/CMakeLists.txt; deliberately sets no C++ standard of its own: the settee targets must
# carry C++20 to their consumers.
cmake_minimum_required(VERSION 3.21)
project(settee_consumer LANGUAGES CXX)

set(SETTEE_CONSUMER_SOURCE_DIR "" CACHE PATH "Use settee through add_subdirectory of this source tree")
option(SETTEE_CONSUMER_REQUIRE_RUNTIME "Fail unless settee::runtime is available" OFF)

if(SETTEE_CONSUMER_SOURCE_DIR)
    # EXCLUDE_FROM_ALL: only the settee targets this project links are built.
    add_subdirectory("${SETTEE_CONSUMER_SOURCE_DIR}" settee EXCLUDE_FROM_ALL)
    if(SETTEE_BUILD_TESTS OR SETTEE_BUILD_BENCH)
        message(FATAL_ERROR "add_subdirectory(settee) turned on settee's tests or benchmarks: "
                            "they must default to off for embedders")
    endif()
else()
    set(components scheduler)
    if(SETTEE_CONSUMER_REQUIRE_RUNTIME)
        list(APPEND components runtime)
    endif()
    find_package(settee 0.1 REQUIRED COMPONENTS ${components})
    message(STATUS "settee ${settee_VERSION} from ${settee_DIR}")
endif()

if(SETTEE_CONSUMER_REQUIRE_RUNTIME AND NOT TARGET settee::runtime)
    message(FATAL_ERROR "settee::runtime is missing")
endif()

add_executable(settee-consumer main.cpp)
target_link_libraries(settee-consumer PRIVATE settee::scheduler)

# Against the installed package: the runtime too, and the umbrella target must carry every
# layer. Through add_subdirectory the scheduler alone shows the mechanics (options default off,
# alias targets, include directories, C++20 carried over) without rebuilding every layer.
if(NOT SETTEE_CONSUMER_SOURCE_DIR)
    if(TARGET settee::runtime)
        target_link_libraries(settee-consumer PRIVATE settee::runtime)
        target_compile_definitions(settee-consumer PRIVATE SETTEE_CONSUMER_WITH_RUNTIME=1)
    endif()
    add_executable(settee-consumer-umbrella main.cpp)
    target_link_libraries(settee-consumer-umbrella PRIVATE settee::settee)
    if(TARGET settee::runtime)
        target_compile_definitions(settee-consumer-umbrella PRIVATE SETTEE_CONSUMER_WITH_RUNTIME=1)
    endif()
endif()

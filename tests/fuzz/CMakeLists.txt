# tests/fuzz — the scene reader under fuzzing (see scene_fuzz.cpp).
#   SETTEE_FUZZ=ON (clang; the asan preset): settee-scene-fuzz, a libFuzzer target; scripts/test's fuzz phase
#                           runs it for a short budget from our scenes and the regressions.
#   always (with the sim layer): settee-scene-fuzz-replay, which ctest runs over the saved
#                           regressions and our scenes.
if(NOT TARGET settee_sim)
    return()
endif()
add_executable(settee-scene-fuzz-replay scene_fuzz.cpp)
settee_target_defaults(settee-scene-fuzz-replay)
target_compile_definitions(settee-scene-fuzz-replay PRIVATE SETTEE_FUZZ_REPLAY)
target_link_libraries(settee-scene-fuzz-replay PRIVATE settee::sim)
add_test(NAME sim.fuzz.regressions
         COMMAND settee-scene-fuzz-replay "${CMAKE_CURRENT_SOURCE_DIR}/regressions" "${PROJECT_SOURCE_DIR}/scenes")
set_tests_properties(sim.fuzz.regressions PROPERTIES LABELS sim TIMEOUT 120)
if(SETTEE_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        message(FATAL_ERROR "SETTEE_FUZZ needs clang (libFuzzer): configure with the asan preset")
    endif()
    add_executable(settee-scene-fuzz scene_fuzz.cpp)
    settee_target_defaults(settee-scene-fuzz)
    target_link_libraries(settee-scene-fuzz PRIVATE settee::sim)
    target_compile_options(settee-scene-fuzz PRIVATE -fsanitize=fuzzer-no-link)
    target_link_options(settee-scene-fuzz PRIVATE -fsanitize=fuzzer)
endif()

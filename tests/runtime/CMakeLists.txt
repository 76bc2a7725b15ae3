# settee-runtime-tests: every tests/runtime/*_test.cpp in one Catch2 executable.
# allocation_counter.cpp holds the counting global operator new the allocation tests read.
file(GLOB settee_runtime_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(settee-runtime-tests allocation_counter.cpp ${settee_runtime_test_sources})
if(COMMAND settee_target_defaults)
    settee_target_defaults(settee-runtime-tests)
    settee_unity_sources(settee-runtime-tests)
endif()
target_link_libraries(settee-runtime-tests PRIVATE settee::runtime settee_catch_main)
find_package(nlohmann_json 3 QUIET)
if(nlohmann_json_FOUND)
    target_link_libraries(settee-runtime-tests PRIVATE nlohmann_json::nlohmann_json)
    target_compile_definitions(settee-runtime-tests PRIVATE SETTEE_TESTS_HAVE_JSON=1)
endif()

# Every test case is its own ctest with a TIMEOUT. The [concurrency] ones also carry the
# "concurrency" label so a ThreadSanitizer build can run just those; hidden [.stress] ones run
# under the "stress" label, sized by SETTEE_STRESS_ROUNDS.
catch_discover_tests(settee-runtime-tests
    TEST_SPEC "~[.]~[concurrency]"
    TEST_PREFIX "runtime."
    PROPERTIES TIMEOUT 120 LABELS "runtime")
catch_discover_tests(settee-runtime-tests
    TEST_SPEC "[concurrency]~[.]"
    TEST_PREFIX "runtime.concurrency."
    TEST_LIST settee_runtime_concurrency_tests
    PROPERTIES TIMEOUT 120)
catch_discover_tests(settee-runtime-tests
    TEST_SPEC "[.stress]"
    TEST_PREFIX "runtime.stress."
    PROPERTIES TIMEOUT 600 LABELS "stress")
# A label list cannot pass through catch_discover_tests' PROPERTIES (the ';' splits it), so the
# discovered concurrency tests get theirs from a script ctest runs after the discovery include.
set(labels_script "${CMAKE_CURRENT_BINARY_DIR}/settee_runtime_labels.cmake")
file(WRITE "${labels_script}"
    "foreach(t IN LISTS settee_runtime_concurrency_tests)\n"
    "    set_tests_properties(\"\${t}\" PROPERTIES LABELS \"runtime;concurrency\")\n"
    "endforeach()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_script}")

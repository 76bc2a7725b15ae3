# settee-runtime-tests: every tests/runtime/*_test.cpp in one Catch2 executable. main.cpp holds
# the Catch2 main and the counting global operator new the allocation tests read.
file(GLOB settee_runtime_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(settee-runtime-tests main.cpp ${settee_runtime_test_sources})
if(COMMAND settee_target_defaults)
    settee_target_defaults(settee-runtime-tests)
endif()
target_link_libraries(settee-runtime-tests PRIVATE settee::runtime Catch2::Catch2)
find_package(nlohmann_json 3 QUIET)
if(nlohmann_json_FOUND)
    target_link_libraries(settee-runtime-tests PRIVATE nlohmann_json::nlohmann_json)
    target_compile_definitions(settee-runtime-tests PRIVATE SETTEE_TESTS_HAVE_JSON=1)
endif()

# Every test case is its own ctest. The [concurrency] ones carry the "concurrency" label so a
# ThreadSanitizer build can run just those; hidden [.stress] ones run under the "stress" label.
catch_discover_tests(settee-runtime-tests
    TEST_SPEC "~[.]~[concurrency]"
    TEST_PREFIX "runtime."
    PROPERTIES TIMEOUT 120 LABELS "runtime")
catch_discover_tests(settee-runtime-tests
    TEST_SPEC "[concurrency]~[.]"
    TEST_PREFIX "runtime.concurrency."
    PROPERTIES TIMEOUT 120 LABELS "runtime;concurrency")
catch_discover_tests(settee-runtime-tests
    TEST_SPEC "[.stress]"
    TEST_PREFIX "runtime.stress."
    PROPERTIES TIMEOUT 600 LABELS "stress")

# settee-sim-tests: every tests/sim/*_test.cpp in one Catch2 executable. Tests that read SOFA's
# example data find it through SETTEE_DATA_PATH and say so (a warning) when it is absent.
if(NOT TARGET settee_sim)
    return()
endif()
file(GLOB settee_sim_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(settee-sim-tests main.cpp ${settee_sim_test_sources})
settee_target_defaults(settee-sim-tests)
target_link_libraries(settee-sim-tests PRIVATE settee::sim Catch2::Catch2)
catch_discover_tests(settee-sim-tests
    TEST_SPEC "~[.]"
    TEST_PREFIX "sim."
    PROPERTIES TIMEOUT 120 LABELS "sim")

# tests/scheduler — one executable for the scheduler layer; every test case is a ctest with a
# TIMEOUT, so a hang (a lost wake-up, a deadlock) fails instead of stalling the run.
file(GLOB scheduler_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(settee-scheduler-tests ${scheduler_test_sources})
settee_target_defaults(settee-scheduler-tests)
settee_unity_sources(settee-scheduler-tests)
target_link_libraries(settee-scheduler-tests PRIVATE settee::scheduler settee_catch_main)
# The fiber layer is internal; its unit test reaches into scheduler/src.
target_include_directories(settee-scheduler-tests PRIVATE ${PROJECT_SOURCE_DIR}/scheduler/src)
if(SETTEE_SCHEDULER_FIBERS)
    target_compile_definitions(settee-scheduler-tests PRIVATE SETTEE_HAVE_FIBERS=1)
else()
    target_compile_definitions(settee-scheduler-tests PRIVATE SETTEE_HAVE_FIBERS=0)
endif()
catch_discover_tests(settee-scheduler-tests
    PROPERTIES TIMEOUT 300 LABELS "scheduler;concurrency")
# The hidden [.stress] cases run under the "stress" label (ctest --preset stress, and the release
# phase of scripts/test), like the runtime's. Sized by SETTEE_STRESS_SCALE: unset, each is a CI
# run of seconds; SETTEE_STRESS_SCALE=100 makes the same cases run for minutes by hand.
catch_discover_tests(settee-scheduler-tests
    TEST_SPEC "[.stress]"
    TEST_PREFIX "scheduler.stress."
    PROPERTIES TIMEOUT 600 LABELS "stress")

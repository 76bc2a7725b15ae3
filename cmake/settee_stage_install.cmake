# settee_stage_install.cmake — `cmake --install` of a build tree into a fresh staging prefix.
#
#   cmake -DBUILD_DIR=<build tree> -DSTAGE_DIR=<prefix> [-DCONFIG=<config>]
#         [-DINCLUDEDIR=<relative include dir, default include>] -P settee_stage_install.cmake
#
# The fixture-setup step of the install consumer test (tests/CMakeLists.txt). The prefix is
# emptied first, so a file that the build no longer installs cannot make the consumer pass.

foreach(var IN ITEMS BUILD_DIR STAGE_DIR)
    if(NOT DEFINED ${var})
        message(FATAL_ERROR "settee_stage_install.cmake: -D${var}=... is required")
    endif()
endforeach()

file(REMOVE_RECURSE "${STAGE_DIR}")
set(config_args)
if(CONFIG)
    set(config_args --config "${CONFIG}")
endif()
execute_process(
    COMMAND "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${STAGE_DIR}" ${config_args}
    RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cmake --install ${BUILD_DIR} failed (${rc})")
endif()

file(GLOB_RECURSE configs "${STAGE_DIR}/*/settee-config.cmake")
if(NOT configs)
    message(FATAL_ERROR "no settee-config.cmake under ${STAGE_DIR}")
endif()
if(NOT INCLUDEDIR)
    set(INCLUDEDIR include)
endif()
if(NOT EXISTS "${STAGE_DIR}/${INCLUDEDIR}/settee/scheduler/scheduler.hpp")
    message(FATAL_ERROR "settee/scheduler/scheduler.hpp was not installed under ${STAGE_DIR}/${INCLUDEDIR}")
endif()
message(STATUS "staged install: ${configs}")

# settee_target_options.cmake — per-target language level, warnings and sanitizers.
#
# Every settee target calls settee_target_defaults(<target>) right after it is created. Nothing
# here touches CMAKE_CXX_FLAGS: an embedder's own targets never see settee's warnings or
# sanitizers.
#
# Sanitizers (SETTEE_SANITIZE = "", "thread", "address", "undefined" or "address,undefined"; the
# fuzz build's coverage instrumentation is not one of them: SETTEE_FUZZ puts it on the sim and
# runtime libraries, CMakeLists.txt): compile flags are PRIVATE. Link flags are PRIVATE on
# executables and shared libraries; a static library is never linked itself, so on those the
# link flags go to the in-tree build interface ($<BUILD_INTERFACE:...>): whatever links an
# instrumented archive inside this build also links the sanitizer runtime it needs. Installed
# packages never carry them.

include_guard(GLOBAL)

set(_settee_sanitize_allowed "" "thread" "address" "undefined" "address,undefined")
if(NOT SETTEE_SANITIZE IN_LIST _settee_sanitize_allowed)
    message(FATAL_ERROR
        "SETTEE_SANITIZE='${SETTEE_SANITIZE}': expected one of '', 'thread', 'address', "
        "'undefined', 'address,undefined' (libFuzzer's coverage instrumentation is SETTEE_FUZZ=ON)")
endif()

## Applies settee's build defaults to <target>: C++20 (PUBLIC on libraries so consumers compile
## the headers as C++20), warnings (PRIVATE) and the SETTEE_SANITIZE instrumentation.
function(settee_target_defaults target)
    if(NOT TARGET ${target})
        message(FATAL_ERROR "settee_target_defaults: '${target}' is not a target")
    endif()
    get_target_property(type ${target} TYPE)

    if(type STREQUAL "INTERFACE_LIBRARY")
        target_compile_features(${target} INTERFACE cxx_std_20)
        return()
    endif()

    if(type STREQUAL "EXECUTABLE")
        target_compile_features(${target} PRIVATE cxx_std_20)
    else()
        target_compile_features(${target} PUBLIC cxx_std_20)
    endif()
    set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)

    if(MSVC)
        target_compile_options(${target} PRIVATE /W4 /permissive- /Zc:__cplusplus)
        if(SETTEE_WERROR)
            target_compile_options(${target} PRIVATE /WX)
        endif()
    else()
        target_compile_options(${target} PRIVATE
            -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual
            -Wcast-align -Wimplicit-fallthrough)
        if(SETTEE_WERROR)
            target_compile_options(${target} PRIVATE -Werror)
        endif()
    endif()

    if(SETTEE_SANITIZE STREQUAL "")
        return()
    endif()
    if(MSVC)
        if(NOT SETTEE_SANITIZE STREQUAL "address")
            message(FATAL_ERROR "SETTEE_SANITIZE='${SETTEE_SANITIZE}': MSVC supports only 'address'")
        endif()
        target_compile_options(${target} PRIVATE /fsanitize=address)
        return()
    endif()

    set(compile_flags -fsanitize=${SETTEE_SANITIZE} -fno-omit-frame-pointer)
    set(link_flags -fsanitize=${SETTEE_SANITIZE})
    if(SETTEE_SANITIZE MATCHES "undefined")
        # Make UBSan findings fail the test instead of printing and carrying on.
        list(APPEND compile_flags -fno-sanitize-recover=undefined)
    endif()
    target_compile_options(${target} PRIVATE ${compile_flags})
    if(type STREQUAL "STATIC_LIBRARY" OR type STREQUAL "OBJECT_LIBRARY")
        target_link_options(${target} INTERFACE $<BUILD_INTERFACE:${link_flags}>)
    else()
        target_link_options(${target} PRIVATE ${link_flags})
    endif()
endfunction()

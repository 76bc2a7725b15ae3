# settee_unity.cmake — compile a target's sources in batches (a "unity" build) that the compiler
# cache can share between checkouts.
#
# Why: scripts/test builds five trees from the same sources, and parsing the same headers (Eigen,
# the sim layer's, Catch2's) again for each of ~150 translation units is most of a cold build.
# Batches of ~8 sources parse them once per batch: a cold ThreadSanitizer build of the sim
# library took 243 s of compiler time as 51 units and 76 s as 7 batches (2026-12-18).
#
# Why not CMake's own UNITY_BUILD: before CMake 3.32 (UNITY_BUILD_RELOCATABLE) its batch files
# include the sources by absolute path, so each clone writes different batch files and ccache,
# which hashes a source's text, never reuses another clone's objects (scripts/test and CI build
# fresh clones). The batch files written here include their sources by a path relative to the
# batch file, identical in every clone whose build tree sits at the same place in it.
#
# What a batch asks of the sources: the files of one target must not define the same name at
# namespace scope, anonymous namespaces included, and a `using namespace` at file scope reaches
# the files after it in the batch. A source that only compiles thanks to an earlier file's
# includes goes unnoticed in a batch; it fails in a build with SETTEE_UNITY_BUILD=OFF.
#
# Which targets: the sim library, the three test executables and the benchmark driver (~125 of
# ~150 files). The scheduler and runtime libraries always compile file by file: they are the
# code the benchmarks time, and a batch would let the optimiser inline across their files, so a
# benchmark would measure the build layout too. Batches are dealt afresh when a target gains
# or loses a file, so that recompiles the whole target once.
#
# SETTEE_UNITY_BUILD (OFF by default, for embedders; every preset turns it on) and
# SETTEE_UNITY_BATCH_SIZE (default 8) are the switches; a target opts in with
# settee_unity_sources(<target>).

include_guard(GLOBAL)

option(SETTEE_UNITY_BUILD "Compile settee's larger targets in batches of sources (faster cold builds)" OFF)
set(SETTEE_UNITY_BATCH_SIZE 8 CACHE STRING "Sources per batch when SETTEE_UNITY_BUILD is on")

## settee_unity_sources(<target> [EXCLUDE <source>...])
## Replaces the .cpp sources of <target> (all of them added before this call) by batch files in
## <target's binary dir>/unity/, each including up to SETTEE_UNITY_BATCH_SIZE of them. The
## sources stay in the target as headers (IDEs still list them; editing one rebuilds its batch).
## EXCLUDE names sources (absolute, or relative to the target's source dir) that keep compiling
## on their own: a file with its own source properties (include folders, definitions), which a
## batch would ignore, or one whose code must not be inlined into its callers. Naming a file
## that is not a source of the target is an error (a misspelt name would otherwise batch the
## file and drop its properties without a word). Does nothing when SETTEE_UNITY_BUILD is off or
## fewer than two sources are left to batch.
function(settee_unity_sources target)
    cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "EXCLUDE")
    if(arg_UNPARSED_ARGUMENTS)
        message(FATAL_ERROR "settee_unity_sources(${target}): unexpected arguments '${arg_UNPARSED_ARGUMENTS}'")
    endif()
    if(NOT SETTEE_UNITY_BUILD)
        return()
    endif()
    if(NOT SETTEE_UNITY_BATCH_SIZE MATCHES "^[1-9][0-9]*$")
        message(FATAL_ERROR "SETTEE_UNITY_BATCH_SIZE='${SETTEE_UNITY_BATCH_SIZE}': expected a positive integer")
    endif()
    get_target_property(sources ${target} SOURCES)
    get_target_property(source_dir ${target} SOURCE_DIR)
    get_target_property(binary_dir ${target} BINARY_DIR)
    set(excluded "")
    foreach(e IN LISTS arg_EXCLUDE)
        cmake_path(ABSOLUTE_PATH e BASE_DIRECTORY "${source_dir}" NORMALIZE)
        list(APPEND excluded "${e}")
    endforeach()
    set(cpp "")
    set(matched "")
    foreach(s IN LISTS sources)
        if(s MATCHES "\\.cpp$")
            cmake_path(ABSOLUTE_PATH s BASE_DIRECTORY "${source_dir}" NORMALIZE)
            if(s IN_LIST excluded)
                list(APPEND matched "${s}")
            else()
                list(APPEND cpp "${s}")
            endif()
        endif()
    endforeach()
    foreach(e IN LISTS excluded)
        if(NOT e IN_LIST matched)
            message(FATAL_ERROR "settee_unity_sources(${target}): EXCLUDE '${e}' is not a .cpp source of the target")
        endif()
    endforeach()
    list(LENGTH cpp count)
    if(count LESS 2)
        return()
    endif()

    # Batches of near-equal size: 27 sources in batches of at most 8 make 7 + 7 + 7 + 6, so
    # the two cores of a -j2 build finish together more often than with 8 + 8 + 8 + 3.
    math(EXPR batches "(${count} + ${SETTEE_UNITY_BATCH_SIZE} - 1) / ${SETTEE_UNITY_BATCH_SIZE}")
    set(dir "${binary_dir}/unity")
    set(outputs "")
    set(index 0)
    foreach(b RANGE 1 ${batches})
        # Sources [index, end) go to batch b: the first (count mod batches) batches take one more.
        math(EXPR size "${count} / ${batches}")
        math(EXPR longer "${count} % ${batches}")
        if(b LESS_EQUAL longer)
            math(EXPR size "${size} + 1")
        endif()
        math(EXPR end "${index} + ${size}")
        set(text "// Generated by cmake/settee_unity.cmake for ${target}: do not edit.\n")
        while(index LESS end)
            list(GET cpp ${index} file)
            file(RELATIVE_PATH rel "${dir}" "${file}")
            string(APPEND text "#include \"${rel}\"\n")
            math(EXPR index "${index} + 1")
        endwhile()
        set(out "${dir}/${target}_${b}.cpp")
        # file(CONFIGURE) rewrites the file only when its text changes: reconfiguring does not
        # rebuild every batch.
        file(CONFIGURE OUTPUT "${out}" CONTENT "${text}" @ONLY)
        list(APPEND outputs "${out}")
    endforeach()
    set_source_files_properties(${cpp} TARGET_DIRECTORY ${target} PROPERTIES HEADER_FILE_ONLY ON)
    target_sources(${target} PRIVATE ${outputs})
endfunction()

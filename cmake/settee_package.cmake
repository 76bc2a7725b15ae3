# settee_package.cmake — `cmake --install` produces a package that find_package(settee) accepts.
#
# What the layers do: each layer installs its library into the export set (`settee-targets`)
# with install(TARGETS settee_<layer> EXPORT settee-targets ...) and installs its public headers.
# What this file does: installs the umbrella target, the exported targets file, the version file
# and settee-config.cmake.
#
# The config must recreate every imported target the exported targets name. A static archive
# carries its PRIVATE dependencies into the export as $<LINK_ONLY:...> (a consumer's link needs
# libboost_context and libhwloc even though no settee header mentions them), so the set is read
# off the targets themselves, after every layer has been configured: the INTERFACE_LINK_LIBRARIES
# of each layer target, which for a static library holds the private dependencies too. Known
# imported targets map to the code that re-finds them:
#
#   Threads::Threads        find_dependency(Threads)             (always)
#   Boost::<c>              find_dependency(Boost COMPONENTS <c>...)
#   PkgConfig::<prefix>     pkg_check_modules(<prefix> IMPORTED_TARGET <module>)  (module as found here)
#   Eigen3::Eigen           find_dependency(Eigen3 NO_MODULE)
#   pugixml::<c>, ZLIB::ZLIB  find_dependency(pugixml) / find_dependency(ZLIB)
#   TBB::<c>, OpenMP::<c>   find_dependency(TBB) / find_dependency(OpenMP)
#
# Plain library names (synchronization on Windows) pass through the export unchanged. An unknown
# imported target is a configure error here rather than a broken package later.

include_guard(GLOBAL)
include(CMakePackageConfigHelpers)

set(SETTEE_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/settee" CACHE STRING
    "Where settee-config.cmake is installed, relative to the prefix")
mark_as_advanced(SETTEE_INSTALL_CMAKEDIR)

# Appends to <out_var> the namespaced target names that <target> exports in its link interface.
function(_settee_exported_link_targets out_var target)
    get_target_property(iface ${target} INTERFACE_LINK_LIBRARIES)
    if(NOT iface)
        set(${out_var} "${${out_var}}" PARENT_SCOPE)
        return()
    endif()
    string(JOIN " " text ${iface})
    # Build-tree-only entries never reach the package.
    string(REGEX REPLACE "\\$<BUILD_INTERFACE:[^>]*>" "" text "${text}")
    string(REGEX MATCHALL "[A-Za-z0-9_]+::[A-Za-z0-9_.+-]+" found "${text}")
    set(${out_var} ${${out_var}} ${found} PARENT_SCOPE)
endfunction()

# Turns the imported targets the exported layers need into config-file code.
function(_settee_dependency_code out_var)
    set(layer_targets ${ARGN})
    set(names)
    foreach(t IN LISTS layer_targets)
        _settee_exported_link_targets(names ${t})
    endforeach()
    list(REMOVE_DUPLICATES names)

    set(boost_components)
    set(code)
    foreach(name IN LISTS names)
        if(name MATCHES "^settee::" OR name STREQUAL "Threads::Threads")
            continue()
        elseif(name MATCHES "^Boost::(.+)$")
            if(NOT CMAKE_MATCH_1 STREQUAL "boost" AND NOT CMAKE_MATCH_1 STREQUAL "headers")
                list(APPEND boost_components ${CMAKE_MATCH_1})
            else()
                string(APPEND code "find_dependency(Boost)\n")
            endif()
        elseif(name MATCHES "^PkgConfig::(.+)$")
            set(prefix ${CMAKE_MATCH_1})
            set(module "${${prefix}_MODULE_NAME}")  # cached by pkg_check_modules
            if(module STREQUAL "")
                set(module ${prefix})
            endif()
            string(APPEND code
                "find_dependency(PkgConfig)\n"
                "pkg_check_modules(${prefix} QUIET IMPORTED_TARGET ${module})\n"
                "if(NOT ${prefix}_FOUND)\n"
                "    set(settee_FOUND FALSE)\n"
                "    set(settee_NOT_FOUND_MESSAGE \"settee was built with ${module}; pkg-config cannot find it here\")\n"
                "    return()\n"
                "endif()\n")
        elseif(name STREQUAL "Eigen3::Eigen")
            string(APPEND code "find_dependency(Eigen3 NO_MODULE)\n")
        elseif(name MATCHES "^pugixml::")
            string(APPEND code "find_dependency(pugixml)\n")
        elseif(name STREQUAL "ZLIB::ZLIB")
            string(APPEND code "find_dependency(ZLIB)\n")
        elseif(name MATCHES "^(TBB|OpenMP)::")
            string(APPEND code "find_dependency(${CMAKE_MATCH_1})\n")
        else()
            message(FATAL_ERROR
                "settee_package: an exported settee target links the imported target '${name}', "
                "which settee-config.cmake does not know how to re-find. Add it to "
                "cmake/settee_package.cmake, or link it PRIVATE from a shared library.")
        endif()
    endforeach()
    if(boost_components)
        list(REMOVE_DUPLICATES boost_components)
        list(JOIN boost_components " " comps)
        string(PREPEND code "find_dependency(Boost COMPONENTS ${comps})\n")
    endif()
    string(REPLACE "find_dependency(PkgConfig)\n" "" rest "${code}")
    if(NOT rest STREQUAL code)  # one find_dependency(PkgConfig) is enough
        set(code "find_dependency(PkgConfig)\n${rest}")
    endif()
    set(${out_var} "${code}" PARENT_SCOPE)
endfunction()

## settee_install_package(EXPORT <set> LAYERS <layer>...)
## Installs the umbrella settee::settee, the export set <set> as settee-targets.cmake,
## settee-config.cmake and settee-config-version.cmake. Call after every layer is configured.
function(settee_install_package)
    cmake_parse_arguments(PARSE_ARGV 0 arg "" "EXPORT" "LAYERS")
    set(layer_targets)
    set(SETTEE_COMPONENTS)
    foreach(layer IN LISTS arg_LAYERS)
        if(TARGET settee_${layer})
            list(APPEND layer_targets settee_${layer})
            list(APPEND SETTEE_COMPONENTS ${layer})
        endif()
    endforeach()
    _settee_dependency_code(SETTEE_FIND_DEPENDENCIES ${layer_targets})

    install(TARGETS settee_settee EXPORT ${arg_EXPORT})
    install(EXPORT ${arg_EXPORT}
            NAMESPACE settee::
            FILE settee-targets.cmake
            DESTINATION "${SETTEE_INSTALL_CMAKEDIR}")

    set(config_dir "${PROJECT_BINARY_DIR}/cmake-package")
    configure_package_config_file(
        "${PROJECT_SOURCE_DIR}/cmake/settee-config.cmake.in"
        "${config_dir}/settee-config.cmake"
        INSTALL_DESTINATION "${SETTEE_INSTALL_CMAKEDIR}")
    # 0.x: a minor version may break the API, so only the same minor is compatible.
    write_basic_package_version_file(
        "${config_dir}/settee-config-version.cmake"
        VERSION ${PROJECT_VERSION}
        COMPATIBILITY SameMinorVersion)
    install(FILES "${config_dir}/settee-config.cmake" "${config_dir}/settee-config-version.cmake"
            DESTINATION "${SETTEE_INSTALL_CMAKEDIR}")
endfunction()

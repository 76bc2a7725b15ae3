# settee::sim — the SOFA-style simulation layer: scene files, meshes, state files (io/), and the
# scene graph, components and actions that emit task graphs onto settee::runtime. Never creates
# threads, atomics or locks. Eigen is public here (component data); pugixml and zlib are private
# (scene files, gzip state files).
#
# The layer needs Eigen, pugixml and zlib; without one of them it is skipped with a message (an
# embedder that only wants the runtime, or a cross build without those libraries).
find_package(Eigen3 3.3 QUIET NO_MODULE)
find_package(pugixml QUIET)
find_package(ZLIB QUIET)
if(NOT Eigen3_FOUND OR NOT pugixml_FOUND OR NOT ZLIB_FOUND)
    message(STATUS "settee: sim layer skipped (needs Eigen3, pugixml and zlib; found: "
                   "Eigen3=${Eigen3_FOUND} pugixml=${pugixml_FOUND} zlib=${ZLIB_FOUND})")
    return()
endif()

file(GLOB_RECURSE settee_sim_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(settee_sim STATIC ${settee_sim_sources})
add_library(settee::sim ALIAS settee_sim)
set_target_properties(settee_sim PROPERTIES EXPORT_NAME sim)
settee_target_defaults(settee_sim)
settee_unity_sources(settee_sim)
target_include_directories(settee_sim
    PUBLIC
        $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE src)
target_link_libraries(settee_sim
    PUBLIC settee::runtime Eigen3::Eigen
    PRIVATE pugixml::pugixml ZLIB::ZLIB)

install(TARGETS settee_sim EXPORT settee-targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# ---- the settee command ------------------------------------------------------------------------
find_package(CLI11 CONFIG QUIET)
if(CLI11_FOUND AND NOT WIN32)
    add_executable(settee app/settee_main.cpp)
    settee_target_defaults(settee)
    target_link_libraries(settee PRIVATE settee::sim CLI11::CLI11)
    install(TARGETS settee RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
else()
    message(STATUS "settee: the settee command is skipped (needs CLI11, Debian: libcli11-dev)")
endif()

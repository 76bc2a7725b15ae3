# settee::runtime — task graphs: annotations -> dependency inference -> compiled DAG -> replay on
# an Executor, graph-level strategies, tracing, DOT. Depends only on settee::scheduler (the
# executor seam); no Boost, no hwloc.
file(GLOB settee_runtime_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(settee_runtime STATIC ${settee_runtime_sources})
add_library(settee::runtime ALIAS settee_runtime)
set_target_properties(settee_runtime PROPERTIES EXPORT_NAME runtime)
if(COMMAND settee_target_defaults)
    settee_target_defaults(settee_runtime)
else()
    target_compile_features(settee_runtime PUBLIC cxx_std_20)
endif()
target_include_directories(settee_runtime
    PUBLIC
        $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE src)
target_link_libraries(settee_runtime PUBLIC settee::scheduler)

install(TARGETS settee_runtime EXPORT settee-targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

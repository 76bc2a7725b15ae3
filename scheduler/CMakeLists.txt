# settee::scheduler — executors (Chase-Lev work stealing, central queue, serial), parking,
# hwloc placement and fibers. Boost.Context and hwloc are PRIVATE: no public header names them.
add_library(settee_scheduler STATIC
    src/scheduler.cpp
    src/work_stealing_pool.cpp
    src/central_queue_executor.cpp
    src/parking.cpp
    src/topology.cpp
    src/process_barrier.cpp
)
add_library(settee::scheduler ALIAS settee_scheduler)
set_target_properties(settee_scheduler PROPERTIES EXPORT_NAME scheduler)
settee_target_defaults(settee_scheduler)
target_include_directories(settee_scheduler
    PUBLIC
        $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE src)
target_link_libraries(settee_scheduler PUBLIC Threads::Threads)

# ---- perturbation (tests only) ----
# SETTEE_SYNC_POINT() hooks sit in public headers too (chase_lev_deque.hpp, wait_counter.hpp), so
# the definition is PUBLIC: inline code compiled in a user of the library must agree with the
# library's own copy (one definition rule), and it calls sync_point(), defined only here.
if(SETTEE_PERTURB)
    target_sources(settee_scheduler PRIVATE src/sync_point.cpp)
    target_compile_definitions(settee_scheduler PUBLIC SETTEE_PERTURB=1)
    message(STATUS "settee scheduler: SETTEE_PERTURB=ON, synchronisation points are perturbed (test build)")
endif()

# ---- hwloc (optional) ----
set(SETTEE_SCHEDULER_HWLOC OFF)
if(SETTEE_WITH_HWLOC)
    find_package(PkgConfig QUIET)
    if(PkgConfig_FOUND)
        pkg_check_modules(HWLOC QUIET IMPORTED_TARGET hwloc)
    endif()
    if(HWLOC_FOUND)
        target_link_libraries(settee_scheduler PRIVATE PkgConfig::HWLOC)
        target_compile_definitions(settee_scheduler PRIVATE SETTEE_HAVE_HWLOC=1)
        set(SETTEE_SCHEDULER_HWLOC ON)
    else()
        message(STATUS "settee: hwloc not found; no pinning, random victims only")
    endif()
endif()

# ---- fibers (optional): Windows fibers on WIN32, Boost.Context elsewhere ----
set(SETTEE_SCHEDULER_FIBERS OFF)
if(SETTEE_WITH_FIBERS)
    if(WIN32)
        target_sources(settee_scheduler PRIVATE src/fiber_context_win32.cpp)
        set(SETTEE_SCHEDULER_FIBERS ON)
    else()
        find_package(Boost 1.69 QUIET COMPONENTS context)  # boost::context::fiber
        if(Boost_FOUND)
            target_sources(settee_scheduler PRIVATE src/fiber_context_boost.cpp)
            target_link_libraries(settee_scheduler PRIVATE Boost::context)
            set(SETTEE_SCHEDULER_FIBERS ON)
        else()
            message(STATUS "settee: Boost.Context not found; suspend() helps instead of switching fibers")
        endif()
    endif()
endif()
if(SETTEE_SCHEDULER_FIBERS)
    target_compile_definitions(settee_scheduler PRIVATE SETTEE_HAVE_FIBERS=1)
endif()
message(STATUS "settee scheduler: hwloc=${SETTEE_SCHEDULER_HWLOC} fibers=${SETTEE_SCHEDULER_FIBERS}")
# Visible to the tests and benches (other directories) of this build.
set(SETTEE_SCHEDULER_HWLOC ${SETTEE_SCHEDULER_HWLOC} CACHE INTERNAL "scheduler built with hwloc")
set(SETTEE_SCHEDULER_FIBERS ${SETTEE_SCHEDULER_FIBERS} CACHE INTERNAL "scheduler built with fibers")

if(WIN32)
    target_link_libraries(settee_scheduler PRIVATE synchronization)
endif()

install(TARGETS settee_scheduler EXPORT settee-targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# settee-sim-tests: every tests/sim/*_test.cpp in one Catch2 executable. Tests that read SOFA's
# example data find it through SETTEE_DATA_PATH and say so (a warning) when it is absent.
if(NOT TARGET settee_sim)
    return()
endif()
file(GLOB settee_sim_test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(settee-sim-tests ${settee_sim_test_sources})
settee_target_defaults(settee-sim-tests)
settee_unity_sources(settee-sim-tests)
# pugixml reads the VTK files back in vtk_recorder_test.cpp, apart from the writer (the sim
# layer found it already; its imported target is visible in that directory only).
find_package(pugixml REQUIRED)
target_link_libraries(settee-sim-tests PRIVATE settee::sim settee_catch_main pugixml::pugixml)
# scene_determinism_test.cpp runs the project's own scenes.
target_compile_definitions(settee-sim-tests PRIVATE SETTEE_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes")
catch_discover_tests(settee-sim-tests
    TEST_SPEC "~[.]"
    TEST_PREFIX "sim."
    PROPERTIES TIMEOUT 120 LABELS "sim")

# The settee command on our own default scene: runs, writes its states, and fails cleanly on a
# missing scene.
if(TARGET settee)
    add_test(NAME sim.command.run_default_scene
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/spring_chain.scn" --steps 200 --threads 2
                     --state "${CMAKE_CURRENT_BINARY_DIR}/command-state")
    set_tests_properties(sim.command.run_default_scene PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "200 steps of 0.0005 s.*states: 1 files")
    add_test(NAME sim.command.missing_scene_fails COMMAND settee run "${CMAKE_CURRENT_BINARY_DIR}/no-such-scene.scn")
    set_tests_properties(sim.command.missing_scene_fails PROPERTIES LABELS sim TIMEOUT 60 WILL_FAIL TRUE)
endif()
if(TARGET settee)
    # 64 independent cubes x 18 tasks each (settee graph --dot lists them): 17 of the implicit
    # step and the state's divergence check.
    add_test(NAME sim.command.many_cubes
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/many_cubes.scn" --steps 100 --threads 2 --strategy coarse)
    set_tests_properties(sim.command.many_cubes PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "100 steps of 0.01 s.*1152 tasks")
endif()
if(TARGET settee)
    add_test(NAME sim.command.cloth
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/cloth.scn" --steps 2 --threads 2)
    set_tests_properties(sim.command.cloth PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "2 steps of 0.01 s")
endif()
if(TARGET settee)
    # The four kinds of objects side by side (rigid, springs, FFD grid, FEM), 0.5 s of motion
    # (200 steps took 52 s under AddressSanitizer).
    add_test(NAME sim.command.four_kinds
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/four_kinds.scn" --steps 50 --threads 2)
    set_tests_properties(sim.command.four_kinds PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "50 steps of 0.01 s")
endif()
if(TARGET settee)
    # A Rigid3d state file holds 7 numbers per frame in X, 6 in V.
    add_test(NAME sim.command.rigid_pendulum
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/rigid_pendulum.scn" --steps 500 --threads 2
                     --state "${CMAKE_CURRENT_BINARY_DIR}/rigid-state")
    set_tests_properties(sim.command.rigid_pendulum PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "500 steps of 0.001 s.*states: 3 files")
endif()
if(TARGET settee)
    # VTK output of the default scene: frames at t = 0, every 10 steps and after the last step.
    add_test(NAME sim.command.vtk_output
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/spring_chain.scn" --steps 25 --threads 2
                     --vtk "${CMAKE_CURRENT_BINARY_DIR}/command-vtk" --vtk-every 10)
    set_tests_properties(sim.command.vtk_output PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "vtk: 1 objects, 4 frames each")
    # A folder that cannot be created (its parent is a file) stops the run with its name.
    add_test(NAME sim.command.vtk_bad_folder
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/spring_chain.scn" --steps 1
                     --vtk "${PROJECT_SOURCE_DIR}/README.md/vtk")
    set_tests_properties(sim.command.vtk_bad_folder PROPERTIES
        LABELS sim TIMEOUT 60 PASS_REGULAR_EXPRESSION "error: cannot create folder .*README.md/vtk")
    # The hanging FEM beam: a legacy VTK mesh, DiagonalMass, corotational tetrahedra.
    add_test(NAME sim.command.fem_beam
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/fem_beam.scn" --steps 20 --threads 2)
    set_tests_properties(sim.command.fem_beam PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "20 steps of 0.01 s")
endif()
if(TARGET settee)
    # The FFD grid carrying a mapped surface and a visual one: 2 states written (grid, surface).
    add_test(NAME sim.command.ffd_grid
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/ffd_grid.scn" --steps 100 --threads 2
                     --state "${CMAKE_CURRENT_BINARY_DIR}/ffd-state")
    set_tests_properties(sim.command.ffd_grid PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "100 steps of 0.01 s.*states: 2 files")
endif()
if(TARGET settee)
    # The four kinds of objects falling on a floor and onto each other: contacts restructure the
    # step graph (recompiles), the run stays finite.
    add_test(NAME sim.command.falling_objects
             COMMAND settee run "${PROJECT_SOURCE_DIR}/scenes/falling_objects.scn" --steps 300 --threads 2)
    set_tests_properties(sim.command.falling_objects PROPERTIES
        LABELS sim TIMEOUT 120 PASS_REGULAR_EXPRESSION "300 steps of 0.01 s.*[1-9][0-9]* recompiles")
endif()

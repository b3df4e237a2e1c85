# Boost.Test executables, one per theme, registered with ctest.
function(dem_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE dem_engine Boost::unit_test_framework)
  target_compile_definitions(${name} PRIVATE BOOST_TEST_DYN_LINK)
  add_test(NAME ${name} COMMAND ${name})
endfunction()
dem_test(test_laws)
dem_test(test_kinematics)
dem_test(test_collision)
dem_test(test_calibration)
dem_test(test_column)
dem_test(test_bead_on_plane)
dem_test(test_gross)
dem_test(test_vtk)
add_test(NAME cli_bad_input COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_cli.sh ${CMAKE_BINARY_DIR}/bin)
dem_test(test_threads)
add_test(NAME paraview_scripts COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_paraview.sh ${CMAKE_BINARY_DIR}/bin)
dem_test(test_dense)
dem_test(test_scenes)
dem_test(test_events)
dem_test(test_stability)
dem_test(test_extreme)
add_test(NAME stability_cli COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_stability_cli.sh ${CMAKE_BINARY_DIR}/bin)
# The short work-precision study (cases/accuracy): fitted orders and the event policy's targets.
# Debian's python (the one with python3-matplotlib), else any python3.
find_program(DEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT DEM_PYTHON)
  find_program(DEM_PYTHON NAMES python3)
endif()
if(DEM_PYTHON)
  add_test(NAME accuracy_short COMMAND ${DEM_PYTHON} ${CMAKE_SOURCE_DIR}/cases/accuracy/study.py --short
           --bin ${CMAKE_BINARY_DIR}/bin --out ${CMAKE_BINARY_DIR}/accuracy_short)
  # Which finished runs the sweeps' --reuse keeps (cases/dense.py).
  add_test(NAME scripts_reuse COMMAND ${DEM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/test_reuse.py)
  # impact_size.py's run folders, nudged aims and report, on stand-in binaries.
  add_test(NAME scripts_impact_size COMMAND ${DEM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/test_impact_size.py)
endif()
# ctest -j2 runs two suites at once on two cores: one OpenMP thread each (the thread tests set
# their own counts), so that no suite's threads wait for a core the other suite holds.
get_property(dem_tests DIRECTORY PROPERTY TESTS)
set_tests_properties(${dem_tests} PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
# Robust runs (issue 10): refusals, provenance, bitwise restarts, signals, failures, fuzzing,
# through the case binaries they run (BIN_DIR after --).
foreach(t test_robust test_robust_fuzz)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE dem_engine Boost::unit_test_framework)
  target_compile_definitions(${t} PRIVATE BOOST_TEST_DYN_LINK)
  add_test(NAME ${t} COMMAND ${t} -- ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(${t} PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
endforeach()

# Tests of lmp-dem (src/lammps), registered only when it is built (top-level CMakeLists.txt). Each
# runs decks on 1 and 2 MPI ranks (mpirun --allow-run-as-root --oversubscribe -np 2) and, where it
# compares with our engine, the native case binaries of build/bin.
find_package(Python3 COMPONENTS Interpreter)
find_program(DEM_MPIRUN mpirun)
if(NOT Python3_Interpreter_FOUND OR NOT DEM_MPIRUN)
  message(STATUS "python3 or mpirun missing: the lmp-dem tests are not registered")
  return()
endif()
foreach(name collision column migration bed bad_input)
  add_test(NAME lammps_${name}
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py ${CMAKE_BINARY_DIR}/bin)
endforeach()
# Under the sanitizers (DEM_SANITIZE) LeakSanitizer is off for lmp-dem: OpenMPI's components
# and hwloc leak at exit from plugins already unloaded (unresolvable frames, no suppression can
# name them). AddressSanitizer's memory errors and UndefinedBehaviorSanitizer stay on.
if(DEM_SANITIZE)
  foreach(name collision column migration bed bad_input)
    set_tests_properties(lammps_${name} PROPERTIES
                         ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endforeach()
endif()

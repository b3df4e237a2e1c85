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

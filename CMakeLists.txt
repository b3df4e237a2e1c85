cmake_minimum_required(VERSION 3.20)
project(granular_dem VERSION 0.1.0 LANGUAGES C CXX)  # C: FindHDF5 probes with a C compiler

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# DEM_OPT: the Release optimisation. The mutation runner (tests/mutation/run) builds its scratch
# copies at "-O1 -fexpensive-optimizations", which compiles a test translation unit up to 1.7x
# faster than -O3; with contraction off (below) they round as -O3 does.
set(DEM_OPT "-O3" CACHE STRING "optimisation flags of Release builds")
set(CMAKE_CXX_FLAGS_RELEASE "${DEM_OPT}")
# The contact loop is arithmetic on 3-vectors: AVX and FMA shorten it by a quarter (measured by
# the benchmark). The build is always local, so the default targets this machine's CPU;
# -DDEM_NATIVE=OFF builds portable binaries (e.g. to run them under valgrind, which does not
# decode AVX-512).
option(DEM_NATIVE "optimise for the building machine's CPU (-march=native)" ON)
if(DEM_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)
# Rounding fixed by the source (models/common.hpp, mul_add): no contraction of a*b + c into
# FMA by the compiler, which chose differently for each template instance and each use of a
# value; the hot loop writes its FMAs out. Eigen's own SIMD off: a 3-vector as a packet of two
# and a scalar costs shuffles in every dot and cross product (README, "Rounding fixed by the
# source").
add_compile_options(-ffp-contract=off)
add_compile_definitions(EIGEN_DONT_VECTORIZE)
# AddressSanitizer + UndefinedBehaviorSanitizer (issue 10): -DDEM_SANITIZE=ON, in its own build
# folder; .ci/run runs the whole suite this way. Any report aborts the test.
option(DEM_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(DEM_SANITIZE)
  # -O1: the whole suite runs sanitized in .ci/run, and at -O3 a sanitized translation unit costs
  # about 100 s of CPU to compile; -O1 keeps the scene suites fast enough to run.
  set(CMAKE_CXX_FLAGS_RELEASE "-O1")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options unit_test_framework)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Restart files (src/restart.hpp): HDF5's C library, Debian's libhdf5-dev.
find_package(HDF5 REQUIRED COMPONENTS C)
# VTK: Debian's libvtk9-dev, or the VTK that ParaView ships (paraview-dev). The two exclude
# each other on Debian 12 (python3-paraview, which pvbatch needs, conflicts with the python of
# libvtk9-dev), so a machine that runs the ParaView scripts builds against ParaView's VTK.
find_package(VTK QUIET COMPONENTS CommonCore CommonDataModel IOXML)
if(NOT VTK_FOUND)
  find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel IOXML
               PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/paraview-5.11/vtk)
endif()
message(STATUS "VTK ${VTK_VERSION} from ${VTK_DIR}")

# The engine: header-only templates, plus the VTK writer compiled once (the only place that
# includes VTK, so the case binaries build fast).
add_library(dem_vtk STATIC src/vtk_writer.cpp)
target_include_directories(dem_vtk PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(dem_vtk PUBLIC Eigen3::Eigen PRIVATE ${VTK_LIBRARIES})
vtk_module_autoinit(TARGETS dem_vtk MODULES ${VTK_LIBRARIES})

# Provenance (src/build_info.hpp): version and git commit at configure time, one small object
# file, so a new commit relinks the binaries instead of recompiling them. CMake configures again
# when git's HEAD moves.
set(DEM_GIT_COMMIT unknown)
set(DEM_GIT_DIRTY false)
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                  OUTPUT_VARIABLE git_head OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE git_rc ERROR_QUIET)
  if(git_rc EQUAL 0)
    set(DEM_GIT_COMMIT ${git_head})
    execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                    OUTPUT_VARIABLE git_status OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(NOT git_status STREQUAL "")
      set(DEM_GIT_DIRTY true)
    endif()
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --absolute-git-dir WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                    OUTPUT_VARIABLE git_dir OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(EXISTS ${git_dir}/logs/HEAD)
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${git_dir}/logs/HEAD)
    endif()
  endif()
endif()
configure_file(src/build_info.cpp.in ${CMAKE_BINARY_DIR}/generated/build_info.cpp @ONLY)
add_library(dem_build_info STATIC ${CMAKE_BINARY_DIR}/generated/build_info.cpp)
target_include_directories(dem_build_info PUBLIC ${CMAKE_SOURCE_DIR})

add_library(dem_engine INTERFACE)
target_include_directories(dem_engine INTERFACE ${CMAKE_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(dem_engine INTERFACE Eigen3::Eigen Boost::program_options
                      nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX dem_vtk dem_build_info ${HDF5_C_LIBRARIES})

# --- One binary per (case, model): build/bin/<case>-<model> --------------------------------
# A model: "<header name>:<class>" in models/. A case: a folder of cases/ with main.cpp.
set(DEM_MODELS
  viscoelastic:Viscoelastic
  walton:Walton
  pournin:Pournin
  pournin_gross:PourninGross)
set(DEM_CASES
  collision
  column
  bead_on_plane
  benchmark
  deposition
  impact)

foreach(model ${DEM_MODELS})
  string(REPLACE ":" ";" parts ${model})
  list(GET parts 0 header)
  list(GET parts 1 class)
  set(dir ${CMAKE_BINARY_DIR}/models/${header})
  file(WRITE ${dir}/selected_model.hpp.in
       "#pragma once\n#include \"models/${header}.hpp\"\nnamespace dem { using SelectedModel = ${class}; }\n")
  configure_file(${dir}/selected_model.hpp.in ${dir}/selected_model.hpp COPYONLY)
  foreach(case ${DEM_CASES})
    add_executable(${case}-${header} cases/${case}/main.cpp)
    target_include_directories(${case}-${header} PRIVATE ${dir})
    target_link_libraries(${case}-${header} PRIVATE dem_engine)
  endforeach()
endforeach()

# Whether this machine's CPUs behave as separate cores (README, Performance).
add_executable(benchmark-cores cases/benchmark/cores.cpp)
find_package(Threads REQUIRED)
target_link_libraries(benchmark-cores PRIVATE OpenMP::OpenMP_CXX Threads::Threads)

# The work-precision study's cost program (cases/accuracy): event-aware against plain velocity
# Verlet, viscoelastic model, column and dense bed.
add_executable(accuracy-cost cases/accuracy/cost.cpp)
target_link_libraries(accuracy-cost PRIVATE dem_engine)

enable_testing()
add_subdirectory(tests)

# LAMMPS adapter (src/lammps, issue 11): build/bin/lmp-dem and its tests, only when Debian's
# liblammps-dev (with its MPI) and fmt are installed. Nothing else needs them.
find_package(LAMMPS CONFIG QUIET)
find_package(fmt QUIET)
if(LAMMPS_FOUND AND fmt_FOUND)
  message(STATUS "LAMMPS ${LAMMPS_VERSION} found: building lmp-dem")
  add_subdirectory(src/lammps)
  add_subdirectory(tests/lammps)
else()
  message(STATUS "liblammps-dev not found: lmp-dem is not built")
endif()

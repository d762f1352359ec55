cmake_minimum_required(VERSION 3.25)
project(bvhlab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(BVHLAB_TESTS "Build the Catch2 test suite" ON)
option(BVHLAB_PYTHON "Build the Python module bvhlab (python/, pybind11)" ON)

# The Python module is a shared object that links the same static libraries as the
# executable, so all of them are position-independent; built once, not twice.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL REQUIRED)                 # exact predicates/constructions, Hausdorff distance
find_package(embree 3 REQUIRED)             # rtcBuildBVH builders and the native baseline
find_package(OpenMesh CONFIG REQUIRED)      # CONFIG: CGAL's FindOpenMesh.cmake fails on Debian
find_package(TBB REQUIRED)                  # parallel builders, EPO, ray batches
find_package(nlohmann_json 3 REQUIRED)      # result JSON, experiment files
find_package(CLI11 CONFIG REQUIRED)         # command-line parsing

# Code generation of every bvhlab target (bvhlab_options below), declared once here so
# that the results record them too.
# -ffp-contract=off: never fuse a multiply and an add. The watertight triangle test
# relies on a*b - c*d rounding the same for two triangles sharing an edge, and every
# SIMD kernel on giving the scalar kernel's bits; GCC fuses intrinsics and plain code
# alike wherever the target has FMA (the AVX-512 kernel's target pragma, -march=native).
# -fno-semantic-interposition: -fPIC alone lets a global function be interposed at load
# time, which stops GCC from inlining it into its callers; nobody interposes bvhlab's.
set(BVHLAB_CODEGEN_FLAGS -ffp-contract=off -fno-semantic-interposition)

# Written into every result JSON (tool.compiler, tool.flags): the flags the code was
# compiled with, including the per-target ones (-fPIC from POSITION_INDEPENDENT_CODE).
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
list(JOIN BVHLAB_CODEGEN_FLAGS " " _codegen)
set(BVHLAB_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}} -fPIC ${_codegen}")
string(STRIP "${BVHLAB_FLAGS}" BVHLAB_FLAGS)
find_package(Git QUIET)
# The commit is read at build time, not at configure time (an incremental build after a
# commit would otherwise record the old one): cmake/git_commit.cmake.
add_custom_target(bvhlab_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DGIT=${GIT_EXECUTABLE}
          -DOUT=${CMAKE_BINARY_DIR}/generated/core/git_commit.hpp -P ${CMAKE_SOURCE_DIR}/cmake/git_commit.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/core/git_commit.hpp
  COMMENT "" VERBATIM)
configure_file(core/build_info.hpp.in ${CMAKE_BINARY_DIR}/generated/core/build_info.hpp @ONLY)

# Common settings of every bvhlab target.
add_library(bvhlab_options INTERFACE)
target_include_directories(bvhlab_options INTERFACE ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_compile_options(bvhlab_options INTERFACE -Wall -Wextra ${BVHLAB_CODEGEN_FLAGS})
target_compile_definitions(bvhlab_options INTERFACE BVHLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Set by the asan preset: tests trim their sizes under the sanitizers' slowdown.
if(BVHLAB_SANITIZED)
  target_compile_definitions(bvhlab_options INTERFACE BVHLAB_SANITIZED=1)
endif()

# One library target per folder; sources are globbed so that a new builder joins by
# adding its file (and registering itself), nothing else.
function(bvhlab_folder_library name dir)
  file(GLOB_RECURSE _src CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
  list(FILTER _src EXCLUDE REGEX "/main\\.cpp$")
  if(NOT _src)  # a folder whose code has not landed yet
    set(_src ${CMAKE_BINARY_DIR}/generated/empty_${name}.cpp)
    file(WRITE ${_src} "")
  endif()
  add_library(${name} STATIC ${_src})
  target_link_libraries(${name} PUBLIC bvhlab_options ${ARGN})
endfunction()

bvhlab_folder_library(bvhlab_core core TBB::tbb nlohmann_json::nlohmann_json)
bvhlab_folder_library(bvhlab_datasets datasets bvhlab_core OpenMeshCore OpenMeshTools)
bvhlab_folder_library(bvhlab_metrics metrics bvhlab_core TBB::tbb CGAL::CGAL)
# CGAL: exact verification of closest hits (traversal/exact.cpp).
bvhlab_folder_library(bvhlab_traversal traversal bvhlab_core TBB::tbb embree CGAL::CGAL)
bvhlab_folder_library(bvhlab_builders builders bvhlab_core bvhlab_metrics TBB::tbb embree)
# Builders and layouts register themselves through static initializers; WHOLE_ARCHIVE
# keeps every one of them in whatever links the layouts or the measuring library.
# layouts/: the layout registry (bvh2, the collapses, Embree's wide trees), above the
# builders (embree4/embree8 call builders/embree.hpp).
bvhlab_folder_library(bvhlab_layouts layouts bvhlab_core "$<LINK_LIBRARY:WHOLE_ARCHIVE,bvhlab_builders>")
# The floors above the algorithms, each using only those below it (docs/library.md):
# measure/ (scene -> build -> layout -> evaluate -> result JSON, CSV, heatmaps), then
# experiments/ (sweeps) and tools/ (advise, stress), then cli/ (the bvhlab command).
bvhlab_folder_library(bvhlab_measure measure bvhlab_core bvhlab_datasets
                      "$<LINK_LIBRARY:WHOLE_ARCHIVE,bvhlab_builders,bvhlab_layouts>" bvhlab_metrics
                      bvhlab_traversal nlohmann_json::nlohmann_json CLI11::CLI11)
add_dependencies(bvhlab_measure bvhlab_git_commit)  # core/git_commit.hpp before its includers
bvhlab_folder_library(bvhlab_experiments experiments bvhlab_measure)
bvhlab_folder_library(bvhlab_tools tools bvhlab_measure)
bvhlab_folder_library(bvhlab_cli cli bvhlab_experiments bvhlab_tools CLI11::CLI11)

# The floors above the algorithms compile as one unity file each: their files are small
# (cli/ is 800 lines in 18 files) and each would otherwise parse CLI11, nlohmann-json
# and the library's headers again, which was four fifths of their compile time. The
# algorithms below stay one file per object: their kernels carry per-file target
# attributes (traversal/detail/), and their anonymous namespaces are not unique.
foreach(_t bvhlab_measure bvhlab_experiments bvhlab_tools bvhlab_cli)
  set_target_properties(${_t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
endforeach()

# Under the sanitizers (the asan preset) the floors above the algorithms compile at -O0:
# they parse options and write JSON, which costs seconds to compile and microseconds to
# run, while the algorithms below them (core to traversal), where the tests spend their
# time, stay at -O1 (docs/robustness.md, "The test budget").
if(BVHLAB_SANITIZED)
  foreach(_t bvhlab_measure bvhlab_experiments bvhlab_tools bvhlab_cli)
    target_compile_options(${_t} PRIVATE -O0)
  endforeach()
endif()

add_executable(bvhlab cli/main.cpp)
target_link_libraries(bvhlab PRIVATE bvhlab_cli)
install(TARGETS bvhlab RUNTIME DESTINATION bin)

# A program of a user's own that times rtcBuildBVH with bvhlab's arguments, to check
# build.embree_call_ms against (scripts/bench_embree_call.sh). Not installed.
add_executable(bvhlab-embree-driver bench/embree_driver.cpp)
target_link_libraries(bvhlab-embree-driver PRIVATE bvhlab_datasets embree TBB::tbb)
# The machine's memory latency and bandwidth, the limits a traversal beyond the caches
# waits on (scripts/bench_layouts.py records them beside its rates). Not installed.
add_executable(bvhlab-membench bench/membench.cpp)
# The chart scripts (`bvhlab plot`, eval's heatmap images), where the binary and the
# Python module look for them once installed (measure/plot_script.cpp).
install(DIRECTORY plot/ DESTINATION share/bvhlab/plot FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)

# An ASan-instrumented extension cannot load into an uninstrumented python: the module
# and its tests are left out of the sanitized build (the release suite covers them).
if(BVHLAB_PYTHON AND NOT BVHLAB_SANITIZED)
  add_subdirectory(python)
endif()

if(BVHLAB_TESTS)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

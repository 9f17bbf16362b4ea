cmake_minimum_required(VERSION 3.22)
# C as well as CXX: VTK 9.1's package looks for MPI::MPI_C (design.md, "Known ground").
project(rover_ops VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(ROVER_BUILD_GUI "Build the Qt/VTK ground station console" ON)
option(ROVER_BUILD_TESTS "Build the tests" ON)
option(ROVER_BUILD_BENCH "Build the benchmarks" ON)
# ASan + UBSan over everything we compile (deploy/build.sh --sanitize, into build-asan/). Any UB
# report aborts, so a test that triggers one fails; tests get the options of
# tests/CMakeLists.txt (leak suppressions from deploy/sanitizers/lsan.supp).
option(ROVER_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# libFuzzer harnesses (clang only; deploy/fuzz.sh, into build-fuzz/). Without it tests/fuzz
# builds the same harnesses as ctest cases that replay the checked-in corpora.
option(ROVER_BUILD_FUZZERS "Build the libFuzzer harnesses (needs clang)" OFF)

add_compile_options(-Wall -Wextra)
# Both sanitized builds compile at -O1: about half the compile time of -O3 under ASan, and stack
# traces that match the source.
if(ROVER_SANITIZE OR ROVER_BUILD_FUZZERS)
  string(REPLACE "-O3" "-O1" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")
  string(REPLACE "-O3" "-O1" CMAKE_C_FLAGS_RELEASE "${CMAKE_C_FLAGS_RELEASE}")
endif()
if(ROVER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ROVER_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ROVER_BUILD_FUZZERS needs clang (deploy/fuzz.sh sets it)")
  endif()
  # Coverage for libFuzzer and both sanitizers on every library; the harness executables add
  # -fsanitize=fuzzer to link libFuzzer's main (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d video)
find_package(CLI11 CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)

if(ROVER_BUILD_GUI)
  find_package(Qt5 5.15 REQUIRED COMPONENTS Widgets Charts)
  find_package(MPI COMPONENTS C)
  find_package(VTK REQUIRED COMPONENTS GUISupportQt RenderingOpenGL2 RenderingCore
               InteractionStyle RenderingFreeType RenderingAnnotation CommonCore CommonDataModel
               FiltersCore FiltersSources)
endif()

# Where the binaries find the default configuration and worlds when no --config-dir is given.
set(ROVER_SOURCE_DEPLOY_DIR "${CMAKE_SOURCE_DIR}/deploy")

# Includes are rooted at the repository (and at the build tree for generated protobuf headers).
include_directories(${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(rover_server)
add_subdirectory(ground_station)

if(ROVER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(ROVER_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

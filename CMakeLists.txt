cmake_minimum_required(VERSION 3.16)
# C is enabled because PCL's config pulls VTK, which needs MPI::MPI_C.
project(facerig VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FACERIG_BUILD_TESTS "Build the GoogleTest suites" ON)
option(FACERIG_BUILD_BENCH "Build the Google Benchmark executables" ON)
option(FACERIG_BUILD_TOOLS "Build the table and preview generators beside the tests (ict_table, ...)" ON)
option(FACERIG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

add_compile_options(-Wall -Wextra)
if(FACERIG_SANITIZE)
  # -O1 -g1 after the build type's flags: the usual ASan trade-off (fast enough, readable
  # stacks); NDEBUG stays as in Release so the instrumented code is the shipped code.
  # UBSan findings abort (no recovery), so a test that triggers one fails.
  add_compile_options(-O1 -g1 -fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Eigen switches to its own aligned allocator under ASan (__SANITIZE_ADDRESS__), while the
  # uninstrumented Debian libceres uses malloc: matrices that cross the boundary (e.g.
  # ceres::GradientChecker's results) would be freed the wrong way. glibc's and ASan's malloc
  # both return 16-byte-aligned memory on x86-64, so keep Eigen on malloc as in Release.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FacerigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(Ceres REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)

include_directories(${CMAKE_CURRENT_SOURCE_DIR})
add_compile_definitions(FACERIG_VERSION="${PROJECT_VERSION}")
# Where tests find ../shared/data (the real faces); absent data makes those tests skip.
set(FACERIG_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH "Shared real face data")

add_subdirectory(core)

foreach(module fixtures capture landmarks rig register retarget track)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
add_subdirectory(cli)

if(FACERIG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  add_subdirectory(fuzz)  # the fuzzers' seed writer; the fuzzers themselves: fuzz/run
endif()
if(FACERIG_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

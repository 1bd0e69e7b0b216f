# Fuzzing (issue: hardening). Two roles:
#  - standalone (`cmake -S fuzz -B build-fuzz` with clang; fuzz/run does this): libFuzzer
#    targets for every reader, built with -fsanitize=fuzzer,address,undefined over the
#    readers' own sources only (no PCL, dlib or Ceres: they build in a minute);
#  - inside the main build: facerig_fuzz_seeds, which writes seed corpora from the fixtures.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.16)
  project(facerig_fuzz C CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "fuzz targets need clang (libFuzzer): CC=clang CXX=clang++ cmake -S fuzz ...")
  endif()
  get_filename_component(root "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
  find_package(nlohmann_json REQUIRED)
  find_package(OpenSSL REQUIRED)
  find_package(Threads REQUIRED)
  set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(-g -O1 ${sanitizers} -fsanitize=fuzzer-no-link)
  add_link_options(${sanitizers})
  add_compile_definitions(FACERIG_VERSION="fuzz")
  include_directories(${root} ${OpenCV_INCLUDE_DIRS})
  add_library(facerig_fuzz_readers STATIC
    ${root}/core/errors.cc ${root}/core/sha256.cc ${root}/core/atomic_file.cc ${root}/core/safe_path.cc
    ${root}/core/mesh.cc ${root}/core/topology.cc ${root}/core/mesh_io.cc
    ${root}/core/ply_io.cc ${root}/core/obj_io.cc ${root}/core/stl_off_io.cc ${root}/core/gltf_io.cc
    ${root}/core/camera.cc ${root}/core/progress.cc
    ${root}/landmarks/landmarks_io.cc ${root}/landmarks/features_io.cc
    ${root}/rig/segments_io.cc ${root}/rig/rig.cc ${root}/rig/weight_matrix.cc
    ${root}/rig/segmentation_mesh.cc ${root}/landmarks/sample_features.cc
    ${root}/retarget/motion_io.cc
    ${root}/track/take_truth.cc ${root}/track/head_pose.cc
    ${root}/capture/colmap_io.cc
    ${root}/cli/pipeline_config.cc)
  target_compile_definitions(facerig_fuzz_readers PUBLIC
    TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
  target_link_libraries(facerig_fuzz_readers PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
    nlohmann_json::nlohmann_json OpenSSL::Crypto Threads::Threads)
  set(FACERIG_FUZZ_TARGETS ply obj stl off gltf json rig calibration colmap_text colmap_binary pipeline)
  foreach(t ${FACERIG_FUZZ_TARGETS})
    add_executable(fuzz_${t} fuzz_${t}.cc)
    target_link_libraries(fuzz_${t} PRIVATE facerig_fuzz_readers)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
else()
  add_executable(facerig_fuzz_seeds make_seeds.cc)
  target_link_libraries(facerig_fuzz_seeds PRIVATE
    facerig::retarget facerig::rig facerig::landmarks facerig::capture facerig::fixtures)
endif()

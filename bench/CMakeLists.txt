# Benchmarks (Google Benchmark). `bench/run` builds what it needs, runs them and writes
# bench/results.json, bench/results.md and the scaling plots. Single run:
#   <build>/bench/bench_rig --benchmark_counters_tabular=true
set(FACERIG_BENCH_TMP "${CMAKE_BINARY_DIR}/bench_tmp")

add_executable(bench_rig bench_rig.cc)
target_link_libraries(bench_rig PRIVATE facerig::rig benchmark::benchmark)
add_executable(bench_capture bench_capture.cc)
target_link_libraries(bench_capture PRIVATE facerig::capture facerig::fixtures benchmark::benchmark)
add_executable(bench_clean bench_clean.cc)
target_link_libraries(bench_clean PRIVATE facerig::capture benchmark::benchmark)
# Curvature, sampling and structured-light decoding on synthetic faces.
add_executable(bench_kernels bench_kernels.cc)
target_link_libraries(bench_kernels PRIVATE facerig::capture facerig::landmarks facerig::fixtures
                      benchmark::benchmark)
# Fit and apply time against vertex and feature count (synthetic faces).
add_executable(bench_scaling bench_scaling.cc)
target_link_libraries(bench_scaling PRIVATE facerig::rig facerig::fixtures benchmark::benchmark)
# Retargeting one frame of a 100k-vertex target after the fit (transfer + eq. 6).
add_executable(bench_retarget bench_retarget.cc)
target_link_libraries(bench_retarget PRIVATE facerig::retarget facerig::fixtures benchmark::benchmark)
# Tracking one frame against a 300k-vertex scan, and plain non-rigid ICP beside it.
add_executable(bench_track bench_track.cc)
target_link_libraries(bench_track PRIVATE facerig::track facerig::fixtures benchmark::benchmark)
# Google Benchmark JSON -> bench/results.json, results.md, gnuplot data (used by bench/run).
add_executable(bench_report bench_report.cc)
target_link_libraries(bench_report PRIVATE nlohmann_json::nlohmann_json)

# Peer: CGAL's Surface_mesh_deformation (libcgal-dev, header-only, GPL). A benchmark only: never
# linked into a facerig library, off by default, and even when on built only by name
# (EXCLUDE_FROM_ALL), so the normal build never compiles it.
option(FACERIG_BENCH_CGAL "Define the bench_cgal target (CGAL peer comparison, GPL)" OFF)
if(FACERIG_BENCH_CGAL)
  find_package(CGAL REQUIRED)
  include(CGAL_Eigen3_support)
  add_executable(bench_cgal EXCLUDE_FROM_ALL bench_cgal.cc)
  target_link_libraries(bench_cgal PRIVATE facerig::rig CGAL::CGAL CGAL::Eigen3_support
                        benchmark::benchmark)
  target_compile_definitions(bench_cgal PRIVATE
    FACERIG_SHARED_DATA="${FACERIG_SHARED_DATA}" FACERIG_BENCH_TMP="${FACERIG_BENCH_TMP}")
endif()

# Benchmarks (Google Benchmark). Run: <build>/bench/bench_rig --benchmark_counters_tabular=true
add_executable(bench_rig bench_rig.cc)
target_link_libraries(bench_rig PRIVATE facerig::rig benchmark::benchmark)
add_executable(bench_capture bench_capture.cc)
target_link_libraries(bench_capture PRIVATE facerig::capture facerig::fixtures benchmark::benchmark)
add_executable(bench_clean bench_clean.cc)
target_link_libraries(bench_clean PRIVATE facerig::capture benchmark::benchmark)

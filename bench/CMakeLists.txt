# Google Benchmark binaries (run pinned: taskset -c 1, --benchmark_out=FILE.json).
add_executable(harrier_ntg_bench ntg_bench.cpp)
target_link_libraries(harrier_ntg_bench PRIVATE harrier::planner harrier::model benchmark::benchmark)
target_compile_options(harrier_ntg_bench PRIVATE ${HARRIER_WARNINGS})

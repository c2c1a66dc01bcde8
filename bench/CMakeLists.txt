# Google Benchmark binaries (run pinned: taskset -c 1, --benchmark_out=FILE.json).
add_executable(harrier_ntg_bench ntg_bench.cpp)
target_link_libraries(harrier_ntg_bench PRIVATE harrier::planner harrier::model benchmark::benchmark)
target_compile_options(harrier_ntg_bench PRIVATE ${HARRIER_WARNINGS})

# The IPOPT collocation comparator on the same problems (collocation.hpp).
add_executable(harrier_collocation_bench collocation_bench.cpp)
target_link_libraries(harrier_collocation_bench PRIVATE harrier::collocation harrier::model benchmark::benchmark)
target_compile_options(harrier_collocation_bench PRIVATE ${HARRIER_WARNINGS})

# The warm-started hover MPC chain, solve by solve (docs/ntg.md: where the p99 comes from).
add_executable(harrier_hover_chain hover_chain.cpp)
target_link_libraries(harrier_hover_chain PRIVATE harrier::planner harrier::model harrier::tracker benchmark::benchmark)
target_compile_options(harrier_hover_chain PRIVATE ${HARRIER_WARNINGS})

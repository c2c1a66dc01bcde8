# Google Benchmark binaries (run pinned: taskset -c 1, --benchmark_out=FILE.json). The hover
# rows time the stored states of data/hover_sequence_6m.csv (hover_sequence.hpp).
set(HARRIER_BENCH_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")
add_compile_definitions(HARRIER_BENCH_DATA_DIR="${HARRIER_BENCH_DATA_DIR}")

# The stored hover states every hover benchmark times, NTG and comparator alike.
add_library(harrier_hover_sequence_lib INTERFACE)
target_include_directories(harrier_hover_sequence_lib INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(harrier_hover_sequence_lib INTERFACE harrier::planner harrier::model)

add_executable(harrier_ntg_bench ntg_bench.cpp user_problem_bench.cpp)
target_link_libraries(harrier_ntg_bench PRIVATE harrier_hover_sequence_lib harrier::examples
                      benchmark::benchmark)
target_compile_options(harrier_ntg_bench PRIVATE ${HARRIER_WARNINGS})

# The warm-started hover MPC chain, solve by solve (docs/ntg.md: where the p99 comes from).
add_executable(harrier_hover_chain hover_chain.cpp)
target_link_libraries(harrier_hover_chain PRIVATE harrier_hover_sequence_lib harrier::tracker
                      benchmark::benchmark CLI11::CLI11)
target_compile_options(harrier_hover_chain PRIVATE ${HARRIER_WARNINGS})

# Writes (--out) or checks (--check) the stored sequences.
add_executable(harrier_hover_sequence hover_sequence_tool.cpp)
target_link_libraries(harrier_hover_sequence PRIVATE harrier_hover_sequence_lib benchmark::benchmark
                      CLI11::CLI11)
target_compile_options(harrier_hover_sequence PRIVATE ${HARRIER_WARNINGS})
if(BUILD_TESTING)
  add_test(NAME hover_sequence_file_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hover_sequence_file_test.sh
                   $<TARGET_FILE:harrier_hover_sequence> ${HARRIER_BENCH_DATA_DIR}/hover_sequence_6m.csv)
  set_tests_properties(hover_sequence_file_test PROPERTIES LABELS fast TIMEOUT 60)
  # The warm solves' iteration tail on the stored states.
  add_test(NAME warm_tail_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/warm_tail_test.sh $<TARGET_FILE:harrier_hover_chain>)
  set_tests_properties(warm_tail_test PROPERTIES LABELS fast TIMEOUT 120)
endif()

add_subdirectory(collocation)

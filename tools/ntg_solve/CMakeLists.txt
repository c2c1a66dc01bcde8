# ntg_solve: one optimal control problem from a protobuf text file (no DDS).
harrier_proto(harrier_ntg_problem_proto ntg_problem.proto)
add_executable(ntg_solve ntg_solve.cpp)
target_compile_options(ntg_solve PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(ntg_solve PRIVATE harrier::planner harrier::examples harrier::config
                      harrier_ntg_problem_proto harrier::json CLI11::CLI11)
if(BUILD_TESTING)
  add_test(NAME ntg_solve_cli_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test/ntg_solve_cli_test.sh
                   $<TARGET_FILE:ntg_solve> ${CMAKE_CURRENT_SOURCE_DIR}/problems
                   ${CMAKE_CURRENT_SOURCE_DIR}/test/data)
  set_tests_properties(ntg_solve_cli_test PROPERTIES LABELS fast TIMEOUT 120)
endif()

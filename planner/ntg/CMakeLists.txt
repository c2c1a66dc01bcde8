# harrier::ntg: NTG trajectory generation over B-spline flat outputs (docs/ntg.md):
# OcpProblem, its collocation evaluator, and the solver (augmented Lagrangian + SQP on
# Ceres). Generic: no vehicle and no paper problem.
add_library(harrier_ntg
  src/ocp.cpp
  src/evaluator_setup.cpp
  src/evaluator.cpp
  src/solver.cpp
  src/solve_context.cpp
  src/augmented_lagrangian.cpp
  src/least_squares.cpp
  src/sqp_iteration.cpp
  src/real_time.cpp
  src/sqp.cpp
)
add_library(harrier::ntg ALIAS harrier_ntg)
target_include_directories(harrier_ntg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_ntg PUBLIC harrier::spline Ceres::ceres Eigen3::Eigen)
target_compile_options(harrier_ntg PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_ntg_test
    SOURCES test/sqp_test.cpp test/evaluator_test.cpp test/structure_test.cpp test/real_time_test.cpp
    # Checked on the paper's problems (the SQP against the AL back end, the evaluator's
    # derivatives).
    LIBS harrier::ntg harrier::planner harrier::examples
  )
endif()

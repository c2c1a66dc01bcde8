# planner/: the generic NTG library (ntg/), the ducted fan's problem family in its terms
# (fan_problem/), the paper's problems written for it (examples/),
# and the product formulation: the receding-horizon hover MPC with its CLF terminal cost.
add_subdirectory(ntg)
add_subdirectory(fan_problem)
add_subdirectory(examples)

# harrier::planner: hover MPC (paper sec. 5.3), CLF, Lyapunov check and the receding
# horizon policy (warm-up, stale plans, keep-alive). Autodiff-heavy formulations live in
# separate translation units to keep compiles short.
add_library(harrier_planner
  src/clf.cpp
  src/forward_flight.cpp
  src/forward_flight_planner.cpp
  src/hover_mpc.cpp
  src/plan_check.cpp
  src/plan_gate.cpp
  src/planner_core.cpp
  src/receding_horizon_planner.cpp
)
add_library(harrier::planner ALIAS harrier_planner)
target_include_directories(harrier_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_planner PUBLIC harrier::ntg harrier::fan_problem harrier::model Ceres::ceres Eigen3::Eigen)
target_compile_options(harrier_planner PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_planner_test
    SOURCES test/feasibility_watch_test.cpp test/forward_flight_test.cpp test/forward_flight_planner_test.cpp test/hover_mpc_test.cpp test/plan_gate_test.cpp test/planner_core_test.cpp
            test/receding_horizon_planner_test.cpp
    LIBS harrier::planner
  )
endif()

if(HARRIER_BUILD_DDS)
  add_subdirectory(app)
endif()

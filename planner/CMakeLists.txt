# harrier::planner: NTG trajectory generation over B-spline outputs (docs/ntg.md).
# Autodiff-heavy formulations live in separate translation units to keep compiles short.
add_library(harrier_planner
  src/bspline.cpp
  src/ocp.cpp
  src/spline_trajectory.cpp
  src/ntg_evaluator.cpp
  src/ntg_solver.cpp
  src/sqp.cpp
  src/pvtol_flat.cpp
  src/clf.cpp
  src/hover_mpc.cpp
  src/min_time.cpp
  src/van_der_pol.cpp
  src/van_der_pol_cost.cpp
)
add_library(harrier::planner ALIAS harrier_planner)
target_include_directories(harrier_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_planner PUBLIC harrier::model Ceres::ceres Eigen3::Eigen)
target_compile_options(harrier_planner PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_planner_test
    SOURCES
      test/bspline_test.cpp
      test/pvtol_ntg_test.cpp
      test/hover_mpc_test.cpp
      test/min_time_test.cpp
      test/sqp_test.cpp
    LIBS harrier::planner
  )
endif()

# ntg_solve CLI (planner/app): problem files in protobuf text format, read through
# services::LoadConfig, so it needs the services tree (HARRIER_BUILD_DDS, the default).
if(HARRIER_BUILD_DDS)
  add_subdirectory(proto)
  add_subdirectory(app)
endif()

# Peer comparator (issue 3): direct collocation (Hargraves & Paris) with IPOPT, apart from
# harrier_planner so that library stays lean.
add_library(harrier_collocation
  src/collocation_ipopt.cpp
  src/collocation_van_der_pol.cpp
  src/collocation_ducted_fan.cpp
)
add_library(harrier::collocation ALIAS harrier_collocation)
target_link_libraries(harrier_collocation PUBLIC harrier::planner PRIVATE PkgConfig::IPOPT)
target_compile_options(harrier_collocation PRIVATE ${HARRIER_WARNINGS})
if(BUILD_TESTING)
  harrier_test(harrier_collocation_test
    SOURCES test/collocation_test.cpp
    LIBS harrier::collocation PkgConfig::IPOPT  # the test drives CollocationNlp directly
  )
endif()

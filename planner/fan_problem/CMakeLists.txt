# harrier::fan_problem: the ducted fan's problem family in NTG form (outputs, the eq. 20
# dynamics row, input and altitude rows, the time cost, the warm-started solve), shared by
# the product's MPCs (harrier::planner) and the paper's examples (harrier::examples).
add_library(harrier_fan_problem src/fan_problem.cpp)
add_library(harrier::fan_problem ALIAS harrier_fan_problem)
target_include_directories(harrier_fan_problem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_fan_problem PUBLIC harrier::ntg harrier::model Ceres::ceres Eigen3::Eigen)
target_compile_options(harrier_fan_problem PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_fan_problem_test
    SOURCES test/fan_problem_test.cpp
    LIBS harrier::fan_problem
  )
endif()

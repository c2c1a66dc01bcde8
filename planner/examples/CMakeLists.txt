# harrier::examples: the paper's problems in NTG form (van der Pol, sec. 4.3; PVTOL
# point-to-point, eq. 3; the ducted fan's minimum-time problem, sec. 5.2).
add_library(harrier_examples
  src/van_der_pol.cpp
  src/van_der_pol_cost.cpp
  src/pvtol_flat.cpp
  src/min_time.cpp
)
add_library(harrier::examples ALIAS harrier_examples)
target_include_directories(harrier_examples PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_examples PUBLIC harrier::ntg harrier::fan_problem harrier::model Ceres::ceres Eigen3::Eigen)
target_compile_options(harrier_examples PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_examples_test
    SOURCES
      test/pvtol_ntg_test.cpp
      test/min_time_test.cpp
    LIBS harrier::examples
  )
endif()

# harrier::spline: B-spline bases and the spline trajectory type (Eigen only). The NTG
# library and every consumer of a planned trajectory share it.
add_library(harrier_spline
  src/bspline.cpp
  src/spline_trajectory.cpp
)
add_library(harrier::spline ALIAS harrier_spline)
target_include_directories(harrier_spline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_spline PUBLIC Eigen3::Eigen)
target_compile_options(harrier_spline PRIVATE ${HARRIER_WARNINGS})

# harrier::model: vehicle models, flat maps, trajectory evaluation, CARE/LQR (Eigen only).
add_library(harrier_model
  src/arena.cpp
  src/customization.cpp
  src/ducted_fan.cpp
  src/ducted_fan_trajectory.cpp
  src/pvtol.cpp
  src/lqr.cpp
  src/steady_flight.cpp
)
add_library(harrier::model ALIAS harrier_model)
target_include_directories(harrier_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_model PUBLIC harrier::spline Eigen3::Eigen)
target_compile_options(harrier_model PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_model_test
    SOURCES
      test/arena_test.cpp
      test/bspline_test.cpp
      test/customization_test.cpp
      test/ducted_fan_test.cpp
      test/pvtol_test.cpp
      test/lqr_test.cpp
      test/steady_flight_test.cpp
    LIBS harrier::model
  )
endif()

add_library(harrier_model
  src/ducted_fan.cpp
  src/pvtol.cpp
  src/lqr.cpp
)
add_library(harrier::model ALIAS harrier_model)
target_include_directories(harrier_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_model PUBLIC Eigen3::Eigen)
target_compile_options(harrier_model PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_model_test
    SOURCES
      test/ducted_fan_test.cpp
      test/pvtol_test.cpp
      test/lqr_test.cpp
    LIBS harrier::model
  )
endif()

add_library(harrier_estimator
  src/ekf.cpp
  src/model_customizer.cpp
)
add_library(harrier::estimator ALIAS harrier_estimator)
target_include_directories(harrier_estimator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_estimator PUBLIC harrier::model Eigen3::Eigen)
target_compile_options(harrier_estimator PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_estimator_test
    SOURCES test/ekf_test.cpp test/model_customizer_test.cpp
    LIBS harrier::estimator
  )
endif()

# The estimator's configuration schema and its translation to EkfConfig: shared by the
# estimator process and the replay tool, so that both build the same filter.
add_subdirectory(config)

if(HARRIER_BUILD_DDS)
  add_subdirectory(app)
endif()

add_library(harrier_tracker
  src/altitude_integrator.cpp
  src/arming_gate.cpp
  src/controller.cpp
  src/mode_manager.cpp
  src/tracker.cpp
)
add_library(harrier::tracker ALIAS harrier_tracker)
target_include_directories(harrier_tracker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_tracker PUBLIC harrier::model Eigen3::Eigen)
target_compile_options(harrier_tracker PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_tracker_test
    SOURCES test/altitude_integrator_test.cpp test/arming_gate_test.cpp test/controller_test.cpp
            test/mode_manager_test.cpp test/tracker_test.cpp
    LIBS harrier::tracker
  )
endif()

if(HARRIER_BUILD_DDS)
  add_subdirectory(app)
endif()

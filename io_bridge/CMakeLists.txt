add_library(harrier_io_bridge
  src/simulator.cpp
  src/plant_loop.cpp
  src/hover_hold.cpp
)
add_library(harrier::io_bridge ALIAS harrier_io_bridge)
target_include_directories(harrier_io_bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_io_bridge PUBLIC harrier::model harrier::estimator Eigen3::Eigen)
target_compile_options(harrier_io_bridge PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  harrier_test(harrier_io_bridge_test
    SOURCES test/simulator_test.cpp test/plant_loop_test.cpp test/hover_hold_test.cpp
    LIBS harrier::io_bridge
  )
endif()

if(HARRIER_BUILD_DDS)
  add_subdirectory(app)
endif()

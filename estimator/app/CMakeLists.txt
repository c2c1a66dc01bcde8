harrier_proto(harrier_estimator_config_proto estimator_config.proto)
add_executable(estimator estimator_main.cpp)
target_compile_options(estimator PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(estimator PRIVATE harrier::estimator harrier::services
                      harrier_estimator_config_proto)
target_include_directories(harrier_estimator_config_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})  # ekf_config_from_proto.hpp

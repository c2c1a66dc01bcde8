harrier_proto(harrier_estimator_config_proto estimator_config.proto)
add_library(harrier_estimator_config INTERFACE)
add_library(harrier::estimator_config ALIAS harrier_estimator_config)
target_include_directories(harrier_estimator_config INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_estimator_config INTERFACE harrier::estimator harrier::config
                      harrier_estimator_config_proto)

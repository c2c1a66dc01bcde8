harrier_proto(harrier_tracker_config_proto tracker_config.proto)
add_executable(tracker tracker_main.cpp)
target_compile_options(tracker PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(tracker PRIVATE harrier::tracker harrier::services
                      harrier_tracker_config_proto harrier_trajectory_conversions)

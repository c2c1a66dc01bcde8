harrier_proto(harrier_tracker_config_proto tracker_config.proto)
add_executable(tracker tracker_main.cpp tracker_io.cpp)
target_compile_options(tracker PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(tracker PRIVATE harrier::tracker harrier::services harrier::config
                      harrier_tracker_config_proto CLI11::CLI11)

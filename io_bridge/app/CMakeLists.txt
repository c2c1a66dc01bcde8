harrier_proto(harrier_io_bridge_config_proto io_bridge_config.proto)
add_executable(io_bridge io_bridge_main.cpp)
target_compile_options(io_bridge PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(io_bridge PRIVATE harrier::io_bridge harrier::services harrier::config
                      harrier_io_bridge_config_proto)

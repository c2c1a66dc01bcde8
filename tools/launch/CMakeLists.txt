# harrier_launch and harrier_latency: supervise a stack and watch its topics.
harrier_proto(harrier_launch_config_proto launch_config.proto)
add_library(harrier_monitor STATIC monitor.cpp)
target_include_directories(harrier_monitor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_monitor PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_monitor PUBLIC harrier::services harrier::json)

add_executable(harrier_launch harrier_launch.cpp)
target_compile_options(harrier_launch PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_launch PRIVATE harrier_monitor harrier::config
                      harrier_launch_config_proto CLI11::CLI11)

add_executable(harrier_latency harrier_latency.cpp)
target_compile_options(harrier_latency PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_latency PRIVATE harrier_monitor CLI11::CLI11)

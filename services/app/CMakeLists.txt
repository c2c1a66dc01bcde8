harrier_proto(harrier_launch_config_proto launch_config.proto)

add_library(harrier_monitor STATIC monitor.cpp)
target_include_directories(harrier_monitor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_monitor PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_monitor PUBLIC harrier::services)

add_executable(harrier_launch harrier_launch.cpp)
target_compile_options(harrier_launch PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_launch PRIVATE harrier_monitor harrier_launch_config_proto
                      CLI11::CLI11)

add_executable(harrier_latency harrier_latency.cpp)
target_compile_options(harrier_latency PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_latency PRIVATE harrier_monitor CLI11::CLI11)

add_library(harrier_tool_util STATIC tool_util.cpp)
target_include_directories(harrier_tool_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_tool_util PRIVATE ${HARRIER_WARNINGS})
find_package(Threads REQUIRED)
target_link_libraries(harrier_tool_util PUBLIC Threads::Threads)

add_executable(harrier_experiment harrier_experiment.cpp)
target_compile_options(harrier_experiment PRIVATE ${HARRIER_WARNINGS})
target_compile_definitions(harrier_experiment PRIVATE HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
target_link_libraries(harrier_experiment PRIVATE harrier::services harrier_tool_util CLI11::CLI11)

add_executable(harrier_failover harrier_failover.cpp)
target_compile_options(harrier_failover PRIVATE ${HARRIER_WARNINGS})
target_compile_definitions(harrier_failover PRIVATE HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
target_link_libraries(harrier_failover PRIVATE harrier::services harrier_tool_util CLI11::CLI11)

# Wake-up lateness of a periodic SCHED_FIFO thread: is this machine fit for the 200 Hz loop?
add_executable(harrier_jitter harrier_jitter.cpp)
target_compile_options(harrier_jitter PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_jitter PRIVATE harrier::services harrier_tool_util CLI11::CLI11)

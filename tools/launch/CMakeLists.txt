# harrier_launch and harrier_latency: supervise a stack and watch its topics.
harrier_proto(harrier_launch_config_proto launch_config.proto)

# Launch files as stacks: bases and overlays resolved, each process's configuration, drift
# from the deployed stack. Knows the schemas of the processes' configurations.
add_library(harrier_launch_description STATIC launch_description.cpp)
target_include_directories(harrier_launch_description PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_launch_description PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_launch_description PUBLIC harrier_launch_config_proto harrier::config
                      PRIVATE harrier_planner_config_proto harrier_tracker_config_proto
                              harrier_estimator_config_proto harrier_io_bridge_config_proto)
add_library(harrier_monitor STATIC monitor.cpp clock_probe.cpp)
target_include_directories(harrier_monitor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_monitor PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_monitor PUBLIC harrier::services harrier::json)

# The launcher's children (start, reap, stop, what they leave behind) and its discovery
# watch: a library of their own for their tests.
add_library(harrier_children STATIC children.cpp discovery_watch.cpp restart_schedule.cpp)
target_include_directories(harrier_children PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_children PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_children PUBLIC spdlog::spdlog fastrtps)

# The launcher's supervision: a launch's children (start order, stop groups), a host's part
# of a deployment (its plan, restarts, how it ended) and the bring-up of every host from
# the console (host launchers' commands, fault injection). A library for its tests.
add_library(harrier_supervisor STATIC launch_children.cpp host_supervisor.cpp bring_up.cpp)
target_include_directories(harrier_supervisor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_supervisor PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_supervisor PUBLIC harrier_children harrier_deployment
                      harrier_launch_config_proto
                      PRIVATE harrier_monitor harrier::services harrier::config harrier::json
                              harrier_tool_util spdlog::spdlog)

add_executable(harrier_launch harrier_launch.cpp)
target_compile_options(harrier_launch PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_launch PRIVATE harrier_supervisor harrier_monitor harrier_children
                      harrier::config harrier_launch_description harrier::trace_analysis
                      harrier_tool_util CLI11::CLI11)

add_executable(harrier_latency harrier_latency.cpp)
target_compile_options(harrier_latency PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_latency PRIVATE harrier_monitor CLI11::CLI11)

# What an outsider (or an identity of a secure deployment) can discover, read and write.
add_executable(harrier_probe harrier_probe.cpp)
target_compile_options(harrier_probe PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_probe PRIVATE harrier::services harrier::json CLI11::CLI11)

# Deployments over several hosts: the description, its checks and what each host needs
# (profiles, commands, systemd units). tinyxml2 edits the QoS profiles file; Fast DDS
# itself parses XML with it.
harrier_proto(harrier_deployment_proto deployment.proto)
target_link_libraries(harrier_deployment_proto PUBLIC harrier_launch_config_proto)
add_library(harrier_deployment STATIC deployment.cpp)
# topics.hpp (names only) for the expected endpoints: no DDS linked.
target_include_directories(harrier_deployment PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${PROJECT_SOURCE_DIR}/services/include)
target_compile_options(harrier_deployment PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_deployment PUBLIC harrier_deployment_proto harrier::config
                      harrier_launch_description PRIVATE tinyxml2::tinyxml2)

add_executable(harrier_deploy harrier_deploy.cpp)
target_compile_options(harrier_deploy PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_deploy PRIVATE harrier_deployment CLI11::CLI11)
target_compile_definitions(harrier_deploy PRIVATE HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
target_link_libraries(harrier_launch PRIVATE harrier_deployment)

if(BUILD_TESTING)
  harrier_test(harrier_deployment_test
    SOURCES test/deployment_test.cpp
    LIBS harrier_deployment)
  target_compile_definitions(harrier_deployment_test PRIVATE
    HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
  harrier_test(harrier_launch_description_test
    SOURCES test/launch_description_test.cpp
    LIBS harrier_launch_description harrier_planner_config_proto)
  target_compile_definitions(harrier_launch_description_test PRIVATE
    HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
  harrier_test(harrier_children_test
    SOURCES test/children_test.cpp test/discovery_watch_test.cpp test/restart_schedule_test.cpp
    LIBS harrier_children)
  harrier_test(harrier_supervisor_test
    SOURCES test/supervisor_test.cpp
    LIBS harrier_supervisor)
  target_compile_definitions(harrier_supervisor_test PRIVATE
    HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
  harrier_test(harrier_clock_probe_test
    SOURCES test/clock_probe_test.cpp
    LIBS harrier_monitor)
endif()

# Campaigns: they run harrier_launch and read its summaries and traces (no DDS of their own).
foreach(tool harrier_experiment harrier_failover)
  add_executable(${tool} ${tool}.cpp)
  target_compile_options(${tool} PRIVATE ${HARRIER_WARNINGS})
  target_compile_definitions(${tool} PRIVATE HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
  target_link_libraries(${tool} PRIVATE harrier::runtime harrier_tool_util harrier::json
                        CLI11::CLI11)
endforeach()
# The failover campaign flies the deployed configurations, read and changed as protobuf
# messages, and judges its traces with harrier::trace_analysis.
target_link_libraries(harrier_failover PRIVATE harrier::trace_analysis harrier::config
                      harrier_deployment harrier_io_bridge_config_proto)
# The experiment flies overlays of the deployed stack with one planner.
target_link_libraries(harrier_experiment PRIVATE harrier::config harrier_launch_config_proto)

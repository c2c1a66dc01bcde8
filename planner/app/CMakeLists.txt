# The planner process: the DDS node around harrier::planner.
harrier_proto(harrier_planner_config_proto planner_config.proto)
add_executable(planner planner_main.cpp planner_io.cpp planner_settings.cpp)
target_compile_options(planner PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(planner PRIVATE harrier::planner harrier::services harrier::config CLI11::CLI11
                      harrier_planner_config_proto)

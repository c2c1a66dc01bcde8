# The planner process: the DDS node around harrier::planner.
harrier_proto(harrier_planner_config_proto planner_config.proto)
# The configuration file's translation, shared by the process and the in-process tests.
add_library(harrier_planner_settings STATIC planner_settings.cpp)
target_include_directories(harrier_planner_settings PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_planner_settings PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_planner_settings PUBLIC harrier::planner harrier::config
                      harrier_planner_config_proto)
add_executable(planner planner_main.cpp planner_node.cpp planner_io.cpp)
target_compile_options(planner PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(planner PRIVATE harrier_planner_settings harrier::services CLI11::CLI11)

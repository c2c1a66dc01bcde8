harrier_proto(harrier_tracker_config_proto tracker_config.proto)
# The configuration file's translation, shared by the process and the in-process tests.
add_library(harrier_tracker_settings STATIC tracker_settings.cpp)
target_include_directories(harrier_tracker_settings PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_tracker_settings PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_tracker_settings PUBLIC harrier::tracker harrier::config
                      harrier_tracker_config_proto)
add_executable(tracker tracker_main.cpp tracker_io.cpp)
target_compile_options(tracker PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(tracker PRIVATE harrier_tracker_settings harrier::services CLI11::CLI11)

# Multi-process DDS tests (label "system"): real processes, a domain per run.
set(out_dir ${CMAKE_BINARY_DIR}/system_test_output)

add_test(NAME system_hover_demo
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/hover_demo_test.sh $<TARGET_FILE:harrier_launch>
                 ${PROJECT_SOURCE_DIR}/deploy/demo.launch.pbtxt ${out_dir})
add_test(NAME system_process_death
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/process_death_test.sh $<TARGET_FILE:harrier_launch>
                 ${PROJECT_SOURCE_DIR}/deploy/demo.launch.pbtxt ${out_dir})
add_test(NAME system_bad_config_refused
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bad_config_test.sh $<TARGET_FILE_DIR:io_bridge>
                 ${PROJECT_SOURCE_DIR}/tests/data)
set_tests_properties(system_hover_demo system_process_death PROPERTIES
                     LABELS system TIMEOUT 180 RUN_SERIAL TRUE)
set_tests_properties(system_bad_config_refused PROPERTIES LABELS system TIMEOUT 60)

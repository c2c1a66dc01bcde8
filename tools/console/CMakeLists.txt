# harrier_console: the operator's commands and online customizations (command_script.hpp).
add_library(harrier_command_script STATIC command_script.cpp)
target_include_directories(harrier_command_script PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_command_script PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_command_script PUBLIC harrier::model)

add_executable(harrier_console harrier_console.cpp)
target_compile_options(harrier_console PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_console PRIVATE harrier_command_script harrier::services
                      harrier::json CLI11::CLI11)

if(BUILD_TESTING)
  harrier_test(harrier_command_script_test
    SOURCES test/command_script_test.cpp
    LIBS harrier_command_script)
endif()

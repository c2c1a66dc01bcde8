# Statistics, files and process spawning for the campaign tools (no DDS).
find_package(Threads REQUIRED)
add_library(harrier_tool_util STATIC tool_util.cpp)
target_include_directories(harrier_tool_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(harrier_tool_util PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_tool_util PUBLIC Threads::Threads)


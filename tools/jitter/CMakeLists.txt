# Wake-up lateness of a periodic SCHED_FIFO thread: is this machine fit for the 200 Hz loop?
add_executable(harrier_jitter harrier_jitter.cpp)
target_compile_options(harrier_jitter PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_jitter PRIVATE harrier::runtime harrier_tool_util harrier::json CLI11::CLI11)

# The EKF run again over a recording's measurements and commands, bit for bit.
add_executable(harrier_estimator_replay harrier_estimator_replay.cpp)
target_compile_options(harrier_estimator_replay PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_estimator_replay PRIVATE harrier::mcap harrier::estimator_config
                      harrier::services harrier::idl harrier::json CLI11::CLI11)

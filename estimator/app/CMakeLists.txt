add_executable(estimator estimator_main.cpp)
target_compile_options(estimator PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(estimator PRIVATE harrier::estimator_config harrier::services)

# In-process closed loops across the algorithm libraries (no DDS).
harrier_test(harrier_integration_test
  SOURCES closed_loop_hover_test.cpp
  LIBS harrier::io_bridge harrier::estimator harrier::tracker harrier::model
)

# ~25 s: the paper's five horizons flown for 24 s each, so not in the "fast" label.
harrier_test(harrier_mpc_loop_test
  SOURCES mpc_closed_loop_test.cpp
  LIBS harrier::io_bridge harrier::estimator harrier::tracker harrier::planner
  LABELS integration
)

# The deployed planner, tracker and estimator configurations (deploy/) flown in one process
# by the cores their processes run; needs the processes' configuration translations.
if(TARGET harrier_planner_settings AND TARGET harrier_tracker_settings)
  harrier_test(harrier_deployed_stack_test
    SOURCES deployed_stack_test.cpp
    LIBS harrier::io_bridge harrier::estimator harrier::estimator_config harrier_planner_settings
         harrier_tracker_settings harrier_launch_description harrier_io_bridge_config_proto
    LABELS integration
  )
  target_compile_definitions(harrier_deployed_stack_test PRIVATE HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
endif()

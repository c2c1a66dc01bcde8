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

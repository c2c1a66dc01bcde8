# In-process closed loops across the algorithm libraries (no DDS).
harrier_test(harrier_integration_test
  SOURCES closed_loop_hover_test.cpp
  LIBS harrier::io_bridge harrier::estimator harrier::tracker harrier::model
)

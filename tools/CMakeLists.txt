# Tools around the stack, one folder each; each links only the libraries it uses.
# Every JSON file or stream a tool writes goes through harrier::json
# (services/config/include/harrier/config/json_file.hpp).
add_subdirectory(common)
add_subdirectory(analysis)
add_subdirectory(ntg_solve)
if(HARRIER_BUILD_DDS)
  add_subdirectory(launch)
  add_subdirectory(campaigns)
  add_subdirectory(jitter)
  add_subdirectory(estimator_replay)
  add_subdirectory(console)
endif()

# Tools around the stack, one folder each; each links only the libraries it uses.
# Every JSON file or stream a tool writes goes through nlohmann-json (tools/common/json_file.hpp).
find_package(nlohmann_json 3 REQUIRED)
add_subdirectory(common)
add_subdirectory(ntg_solve)
if(HARRIER_BUILD_DDS)
  add_subdirectory(launch)
  add_subdirectory(campaigns)
  add_subdirectory(jitter)
  add_subdirectory(estimator_replay)
endif()

# services/: the only code that touches DDS, protobuf configuration and process plumbing.
protobuf_generate_cpp(options_srcs options_hdrs proto/harrier_options.proto
                      proto/model_config.proto)

add_library(harrier_config_options STATIC ${options_srcs})
target_include_directories(harrier_config_options PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(harrier_config_options PUBLIC protobuf::libprotobuf)
set_target_properties(harrier_config_options PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Process configuration schemas (one per process; shared messages in common_config).
# harrier_proto(NAME PROTO...) builds a static library of generated protobuf code.
function(harrier_proto name)
  protobuf_generate(LANGUAGE cpp OUT_VAR srcs PROTOS ${ARGN}
                    IMPORT_DIRS ${PROJECT_SOURCE_DIR}/services/proto ${CMAKE_CURRENT_SOURCE_DIR}
                    PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(${name} PUBLIC harrier_config_options protobuf::libprotobuf)
endfunction()

add_library(harrier_services STATIC
  src/config.cpp
  src/conversions.cpp
  src/dds.cpp
  src/log.cpp
  src/node.cpp
  src/runtime.cpp
  src/latency.cpp)
add_library(harrier::services ALIAS harrier_services)
target_include_directories(harrier_services PUBLIC include)
target_compile_definitions(harrier_services PRIVATE
  HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
target_compile_options(harrier_services PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_services
  PUBLIC harrier::idl harrier::model harrier_config_options spdlog::spdlog Eigen3::Eigen
  PRIVATE CLI11::CLI11)

add_subdirectory(app)
add_subdirectory(record)

if(BUILD_TESTING)
  harrier_proto(harrier_services_test_proto test/test_config.proto)
  harrier_test(harrier_services_test
    SOURCES test/config_test.cpp test/runtime_test.cpp
    LIBS harrier::services harrier_services_test_proto)
endif()

# Trajectory conversions need the planner library; only the planner and tracker link them.
add_library(harrier_trajectory_conversions STATIC src/trajectory_conversions.cpp)
target_include_directories(harrier_trajectory_conversions PUBLIC include)
target_compile_options(harrier_trajectory_conversions PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_trajectory_conversions PUBLIC harrier::idl harrier::planner)

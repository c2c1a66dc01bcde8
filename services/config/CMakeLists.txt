# harrier::config: configuration files in protobuf text format, validated once at start-up
# against the rules written in their schemas (proto/harrier_options.proto). No DDS, so the
# DDS-free tools (ntg_solve) read their files with it too.
protobuf_generate_cpp(options_srcs options_hdrs proto/harrier_options.proto
                      proto/model_config.proto)
add_library(harrier_config_options STATIC ${options_srcs})
target_include_directories(harrier_config_options PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(harrier_config_options PUBLIC protobuf::libprotobuf)
set_target_properties(harrier_config_options PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(harrier_config STATIC src/config.cpp src/model_config.cpp)
add_library(harrier::config ALIAS harrier_config)
target_include_directories(harrier_config PUBLIC include)
target_compile_options(harrier_config PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_config PUBLIC harrier_config_options harrier::model
                      protobuf::libprotobuf Eigen3::Eigen)

# harrier::json: how the tools write their JSON reports (json_file.hpp; header only).
add_library(harrier_json INTERFACE)
add_library(harrier::json ALIAS harrier_json)
target_include_directories(harrier_json INTERFACE include)
target_link_libraries(harrier_json INTERFACE nlohmann_json::nlohmann_json)

# harrier_proto(NAME PROTO...): a static library of the generated code of a process's
# configuration schema (one per process, beside it; shared messages in proto/).
function(harrier_proto name)
  set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/${name})
  file(MAKE_DIRECTORY ${out_dir})
  protobuf_generate(LANGUAGE cpp OUT_VAR srcs PROTOS ${ARGN}
                    IMPORT_DIRS ${PROJECT_SOURCE_DIR}/services/config/proto ${CMAKE_CURRENT_SOURCE_DIR}
                    PROTOC_OUT_DIR ${out_dir})
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC ${out_dir})
  target_link_libraries(${name} PUBLIC harrier_config_options protobuf::libprotobuf)
endfunction()

if(BUILD_TESTING)
  harrier_proto(harrier_config_test_proto test/test_config.proto)
  harrier_test(harrier_config_test
    SOURCES test/config_test.cpp
    LIBS harrier::config harrier_config_test_proto)
endif()

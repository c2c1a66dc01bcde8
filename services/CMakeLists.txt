# harrier::runtime: the process skeleton without DDS (clock, shutdown signals, domain id,
# sample statistics), for the tools that supervise processes but publish nothing.
add_library(harrier_runtime STATIC src/runtime.cpp src/latency.cpp)
add_library(harrier::runtime ALIAS harrier_runtime)
target_include_directories(harrier_runtime PUBLIC include)
target_compile_options(harrier_runtime PRIVATE ${HARRIER_WARNINGS})

# harrier::services: the DDS runtime, the only library that touches Fast DDS: RAII
# entities, the node skeleton (options, signals, exit codes), message <-> struct
# conversions, logging, latency statistics.
add_library(harrier_services STATIC
  src/conversions.cpp
  src/customization_conversions.cpp
  src/trajectory_conversions.cpp
  src/dds.cpp
  src/log.cpp
  src/node.cpp
  src/rtps_guard.cpp
  src/rtps_guard_payload.cpp
  src/rtps_guard_state.cpp
  src/security.cpp)
add_library(harrier::services ALIAS harrier_services)
target_include_directories(harrier_services PUBLIC include)
target_compile_definitions(harrier_services PRIVATE
  HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
target_compile_options(harrier_services PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_services
  PUBLIC harrier::runtime harrier::idl harrier::model spdlog::spdlog Eigen3::Eigen
  PRIVATE harrier::config CLI11::CLI11 OpenSSL::Crypto tinyxml2::tinyxml2)

add_subdirectory(record)

if(BUILD_TESTING)
  harrier_test(harrier_services_test
    SOURCES test/runtime_test.cpp test/rtps_guard_test.cpp
    LIBS harrier::services)
  # Runs deploy/security_setup.sh (openssl) into a temporary directory.
  harrier_test(harrier_security_test
    SOURCES test/security_test.cpp
    LIBS harrier::services)
  target_compile_definitions(harrier_security_test PRIVATE
    HARRIER_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")
  # libFuzzer on the RTPS guard's parser (clang, outside this build's compiler): 20 s.
  add_test(NAME harrier_rtps_guard_fuzz
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/rtps_guard_fuzz 20)
  set_tests_properties(harrier_rtps_guard_fuzz PROPERTIES LABELS fuzz TIMEOUT 180)
endif()

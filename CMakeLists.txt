cmake_minimum_required(VERSION 3.22)
project(harrier VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Lets a developer build only the DDS-free algorithm libraries and their tests.
option(HARRIER_BUILD_DDS "Build the DDS processes (needs Fast DDS and fastddsgen)" ON)
option(HARRIER_BUILD_BENCH "Build the Google Benchmark binaries" ON)
include(CTest)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Protobuf REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()
if(HARRIER_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
if(HARRIER_BUILD_DDS)
  find_package(fastcdr REQUIRED)
  find_package(fastrtps REQUIRED)
  # DDS Security: credentials checked before Fast DDS reads them (services/security.hpp);
  # tinyxml2 also edits the deployments' QoS profiles (tools/launch).
  find_package(OpenSSL 3 REQUIRED)
  find_package(tinyxml2 REQUIRED)
  find_program(FASTDDSGEN fastddsgen REQUIRED)
endif()

# Every process lands in bin/, where harrier_launch looks for its siblings.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

set(HARRIER_WARNINGS -Wall -Wextra -Wpedantic)

# harrier_test(NAME SOURCES... LIBS... [LABELS ...]): one gtest executable per component.
function(harrier_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_compile_options(${name} PRIVATE ${HARRIER_WARNINGS})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  if(NOT T_LABELS)
    set(T_LABELS fast)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT 300)
endfunction()

# Layers, bottom up (docs/design.md "Layout"; tests/deps/check_layers.py enforces them):
# model <- planner/ntg <- planner; config and the DDS runtime (services/) <- the processes
# in each component's app/ and the tools. Algorithm libraries never see DDS or protobuf.
add_subdirectory(model)
add_subdirectory(services/config)
if(HARRIER_BUILD_DDS)
  add_subdirectory(idl)
  add_subdirectory(services)
endif()
add_subdirectory(planner)
add_subdirectory(estimator)
add_subdirectory(tracker)
add_subdirectory(io_bridge)
add_subdirectory(tools)
add_subdirectory(tests)
if(HARRIER_BUILD_BENCH)
  add_subdirectory(bench)
endif()

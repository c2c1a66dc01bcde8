# Reading and judging the launcher's traces (no DDS, no protobuf): the campaigns' figures.
add_library(harrier_trace_analysis STATIC src/traces.cpp)
add_library(harrier::trace_analysis ALIAS harrier_trace_analysis)
target_include_directories(harrier_trace_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(harrier_trace_analysis PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_trace_analysis PRIVATE harrier::model)

if(BUILD_TESTING)
  harrier_test(harrier_trace_analysis_test
    SOURCES test/traces_test.cpp
    LIBS harrier::trace_analysis harrier::model)
endif()

# harrier::collocation: the peer comparator. The same problems as NTG's, by direct
# collocation (Hargraves & Paris) solved with IPOPT, apart from the product libraries.
add_library(harrier_collocation
  src/collocation_ipopt.cpp
  src/collocation_van_der_pol.cpp
  src/collocation_ducted_fan.cpp
  src/collocation_pvtol.cpp
)
add_library(harrier::collocation ALIAS harrier_collocation)
target_include_directories(harrier_collocation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(harrier_collocation PUBLIC harrier::planner harrier::examples
                      PRIVATE PkgConfig::IPOPT)
target_compile_options(harrier_collocation PRIVATE ${HARRIER_WARNINGS})
if(BUILD_TESTING)
  harrier_test(harrier_collocation_test
    SOURCES test/collocation_test.cpp
    LIBS harrier::collocation PkgConfig::IPOPT  # the test drives CollocationNlp directly
  )
endif()

add_executable(harrier_collocation_bench collocation_bench.cpp)
target_link_libraries(harrier_collocation_bench PRIVATE harrier::collocation
                      harrier_hover_sequence_lib benchmark::benchmark)
target_compile_options(harrier_collocation_bench PRIVATE ${HARRIER_WARNINGS})

if(BUILD_TESTING)
  # The layering rules on every library's and process's #include lines (no build needed,
  # so also with HARRIER_BUILD_DDS=OFF); the self-test plants faults to prove it can fail.
  add_test(NAME dependency_rules
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/deps/check_layers.py ${PROJECT_SOURCE_DIR})
  add_test(NAME dependency_rules_self_test
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/deps/check_layers.py --self-test
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(dependency_rules dependency_rules_self_test PROPERTIES
                       LABELS fast TIMEOUT 60)
  add_subdirectory(integration)
  if(HARRIER_BUILD_DDS)
    add_subdirectory(system)
  endif()
endif()

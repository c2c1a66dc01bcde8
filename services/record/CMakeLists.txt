# services/record: MCAP recording and replay of DDS traffic.
#   harrier_mcap        MCAP writer/reader, no DDS (tools, tests, fuzzer)
#   harrier_record_dds  type-agnostic DDS type, topic catalogue with the embedded IDL
#   harrier_record / harrier_replay / harrier_bag  (app/)

find_package(ZLIB REQUIRED)            # crc32 of the MCAP CRCs

add_library(harrier_mcap STATIC src/mcap_writer.cpp src/mcap_reader.cpp)
add_library(harrier::mcap ALIAS harrier_mcap)
target_include_directories(harrier_mcap PUBLIC include)
target_compile_options(harrier_mcap PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_mcap PRIVATE ZLIB::ZLIB)

# The IDL text of every family, embedded at build time (MCAP schemas, encoding "omgidl").
set(record_families common measurement command state mission trajectory planner_status
                    customization)
set(idl_texts_hpp ${CMAKE_CURRENT_BINARY_DIR}/gen/harrier/record/idl_texts.hpp)
set(idl_inputs)
foreach(family IN LISTS record_families)
  list(APPEND idl_inputs ${HARRIER_IDL_DIR}/${family}.idl)
endforeach()
add_custom_command(
  OUTPUT ${idl_texts_hpp}
  COMMAND ${CMAKE_COMMAND} -DIDL_DIR=${HARRIER_IDL_DIR} -DOUTPUT=${idl_texts_hpp}
          "-DFAMILIES=${record_families}" -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_idl.cmake
  DEPENDS ${idl_inputs} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_idl.cmake
  COMMENT "embedding the IDL texts for MCAP schemas"
  VERBATIM)

add_library(harrier_record_dds STATIC src/catalog.cpp src/raw_type.cpp src/raw_endpoints.cpp
            ${idl_texts_hpp})
add_library(harrier::record ALIAS harrier_record_dds)
target_include_directories(harrier_record_dds PUBLIC include ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_compile_options(harrier_record_dds PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_record_dds PUBLIC harrier::mcap harrier::services fastrtps)

if(BUILD_TESTING)
  harrier_test(harrier_mcap_test
    SOURCES test/mcap_test.cpp
    LIBS harrier::mcap)
  target_compile_definitions(harrier_mcap_test PRIVATE
    HARRIER_MCAP_CORPUS="${PROJECT_SOURCE_DIR}/tests/data/mcap_corpus")
  harrier_test(harrier_record_test
    SOURCES test/record_test.cpp
    LIBS harrier::record harrier::idl)
  # libFuzzer on the reader (clang, outside this build's compiler): 20 s from the seed corpus.
  add_test(NAME harrier_mcap_fuzz
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR}/mcap_fuzz 20)
  set_tests_properties(harrier_mcap_fuzz PROPERTIES LABELS fuzz TIMEOUT 180)
endif()

add_executable(harrier_record app/harrier_record.cpp)
target_compile_options(harrier_record PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_record PRIVATE harrier::record CLI11::CLI11
                      harrier::json)

add_executable(harrier_bag app/harrier_bag.cpp)
target_compile_options(harrier_bag PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_bag PRIVATE harrier::mcap harrier::idl CLI11::CLI11
                      harrier::json)

add_executable(harrier_replay app/harrier_replay.cpp)
target_compile_options(harrier_replay PRIVATE ${HARRIER_WARNINGS})
target_link_libraries(harrier_replay PRIVATE harrier::record CLI11::CLI11
                      harrier::json)

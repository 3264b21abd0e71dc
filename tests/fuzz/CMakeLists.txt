# libFuzzer targets (clang only): configure with the `fuzz` preset, or run
# scripts/fuzz. Each fuzz_<name>.cpp is one target; its seed corpus is
# corpus/<name>/. A ctest per target runs it for YPSRIG_FUZZ_SECONDS on a copy
# of its corpus, so the bounded run is part of the fuzz build's ctest (label
# fuzz). The clang-asan preset builds them next to the whole test suite.
set(YPSRIG_FUZZ_SECONDS 20 CACHE STRING "Seconds per fuzz target in ctest")
set(YPSRIG_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed= of the ctest runs (0: a random seed)")
file(GLOB YPSRIG_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${YPSRIG_FUZZ_SOURCES})
  get_filename_component(target ${src} NAME_WE)
  string(REGEX REPLACE "^fuzz_" "" name ${target})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE ypsrig::rig ypsrig::build_flags)
  target_compile_definitions(${target} PRIVATE YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz.${name}
           COMMAND ${CMAKE_COMMAND} -E env UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
                   ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:${target}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${YPSRIG_FUZZ_SECONDS}
                   ${YPSRIG_FUZZ_SEED} ${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
# The results server's URL parser lives in ypsrig::results.
if(TARGET fuzz_server_url)
  target_link_libraries(fuzz_server_url PRIVATE ypsrig::results)
endif()
# The operator station's request handling lives in ypsrig::station.
if(TARGET fuzz_station_request)
  target_link_libraries(fuzz_station_request PRIVATE ypsrig::station)
endif()

# SIGINT / SIGTERM to `ypsrig run` during a move and during a capture, timed
# from the hardware's side: the run's stage and LEDs are Modbus devices of a
# separate `ypsrig sim serve --events` (label `signals`; also `threads`: the
# signal thread of `ypsrig run` and the server thread, for the TSan build).
# bench/signal_to_safe.sh runs it N times and prints the distribution.
# test_early_stops_and_pipes: closed pipes and stops before the run is
# recorded, on the in-process simulated rig.
add_executable(test_signals test_signals.cpp test_early_stops_and_pipes.cpp)
target_include_directories(test_signals PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(test_signals PRIVATE ypsrig::rig GTest::gtest GTest::gtest_main
                                           ypsrig::build_flags)
target_compile_definitions(test_signals PRIVATE
  YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
add_dependencies(test_signals ypsrig)
gtest_discover_tests(test_signals PROPERTIES LABELS signals TIMEOUT 60 DISCOVERY_TIMEOUT 60)
set_property(DIRECTORY APPEND PROPERTY LABELS threads)
add_dependencies(ypsrig_threaded_tests test_signals)

# The operator station's server (rig/station) on real sockets on loopback,
# with a fake rig backend and a real journal (label `unit`; built by the
# TSan phase too, label `threads`: the I/O thread, the run's worker thread
# and the clients).
add_executable(test_station_server test_station_server.cpp)
target_include_directories(test_station_server PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_station_server PRIVATE ypsrig::station GTest::gtest GTest::gtest_main
                                                  ypsrig::build_flags)
gtest_discover_tests(test_station_server PROPERTIES LABELS unit TIMEOUT 60
                     DISCOVERY_TIMEOUT 60)
add_dependencies(ypsrig_threaded_tests test_station_server)
# Both labels (gtest_discover_tests takes one): as tests/CMakeLists.txt does.
set(_labels ${CMAKE_CURRENT_BINARY_DIR}/threads_station_server.cmake)
file(WRITE ${_labels} "if(test_station_server_TESTS)\n"
                      "  set_tests_properties(\${test_station_server_TESTS} PROPERTIES LABELS \"unit;threads\")\n"
                      "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${_labels})

# `ypsrig station serve` on a Modbus rig served by `ypsrig sim serve` (two
# processes; label `modbus` like tests/modbus, and `nightly`): Stop mid-move,
# then LEDs off and the stage stopped as a libmodbus peer reads them.
add_executable(test_station_hardware test_station_hardware.cpp)
target_include_directories(test_station_hardware PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_station_hardware PRIVATE nlohmann_json::nlohmann_json GTest::gtest
                                                    GTest::gtest_main PkgConfig::LIBMODBUS
                                                    ypsrig::build_flags)
target_compile_definitions(test_station_hardware PRIVATE YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                         YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
add_dependencies(test_station_hardware ypsrig)
gtest_discover_tests(test_station_hardware PROPERTIES LABELS modbus TIMEOUT 60
                     DISCOVERY_TIMEOUT 60)

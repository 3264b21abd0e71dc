# Modbus integration tests over loopback (label `modbus`; the whole group is
# also part of the protocol-level nightly run, label `nightly`, set on the
# directory because gtest_discover_tests cannot pass a list of labels):
#  - test_modbus_loopback: ModbusLink, ModbusStage and ModbusLedBank against the
#    simulator server running in-process (faults, every shipped map);
#  - test_modbus_protocol: `ypsrig sim serve` as a separate
#    process — the Stage/LedBank contract suites for every map, mbpoll,
#    pymodbus and RTU through a socat pty pair (skipped when a peer is missing);
#  - test_modbus_server: `ypsrig sim serve` against hostile peers (malformed
#    requests, the client cap, slow and silent clients, --listen, a prompt
#    stop) and its request handler (RegisterEngine) without sockets.
foreach(name loopback protocol server)
  add_executable(test_modbus_${name} test_modbus_${name}.cpp)
  target_link_libraries(test_modbus_${name} PRIVATE ypsrig::rig GTest::gtest GTest::gmock
                                                    GTest::gtest_main PkgConfig::LIBMODBUS
                                                    ypsrig::build_flags)
  target_compile_definitions(test_modbus_${name} PRIVATE
    YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    YPSRIG_EXE="$<TARGET_FILE:ypsrig>")
  add_dependencies(test_modbus_${name} ypsrig)
endforeach()
gtest_discover_tests(test_modbus_loopback PROPERTIES LABELS modbus TIMEOUT 30 DISCOVERY_TIMEOUT 60)
gtest_discover_tests(test_modbus_protocol PROPERTIES LABELS modbus TIMEOUT 60
                     DISCOVERY_TIMEOUT 60)
gtest_discover_tests(test_modbus_server PROPERTIES LABELS modbus TIMEOUT 60 DISCOVERY_TIMEOUT 60)
# `threads`: the server thread and the clients, run under TSan (scripts/test).
set_property(DIRECTORY PROPERTY LABELS nightly threads)
add_dependencies(ypsrig_threaded_tests test_modbus_loopback test_modbus_protocol
                 test_modbus_server)

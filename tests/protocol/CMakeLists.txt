# Protocol-level tests (issue 9): the real drivers (libmodbus, libusb) against
# the protocol-level simulators (ModbusSimServer on 127.0.0.1, the emulated
# USB board through umockdev) sharing one SimWorld; protocol_rig.hpp.
#  - test_fault_matrix.cpp: one ctest entry per fault-matrix row
#    (protocol.faults.ROW, labels protocol and nightly);
#  - test_nightly_regression.cpp: procedures/nightly-regression.yaml through
#    `ypsrig run` (protocol.nightly_regression, labels protocol and nightly);
#    its JUnit, record and journal land in ${CMAKE_BINARY_DIR}/nightly/;
#  - test_track_latency.cpp: the track step's latency through the real
#    capture drivers (protocol.track_latency, labels protocol and nightly).
# Like tests/usb they run under umockdev-wrapper and report SKIPPED (77)
# without umockdev, never passed.
set(YPSRIG_PROTOCOL_SKIP_CODE 77)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
option(YPSRIG_USB_EMULATION "Build and run the emulated USB board tests (needs umockdev)" ON)

# Every row of the matrix (TEST_F names in test_fault_matrix.cpp). A name here
# without its test fails ("no test matched the filter").
set(YPSRIG_FAULT_ROWS
  NoFault
  ModbusTimeout ModbusLateReply ModbusDroppedConnection ModbusExceptionReply StageAlarm StageStall
  UsbTimeout UsbOneFrameLost UsbStall UsbDisconnect UsbBadCrc UsbShortFrame
  DeadLed Saturation StrayLight Reflection)
set(YPSRIG_NIGHTLY_DIR ${CMAKE_BINARY_DIR}/nightly)

if(YPSRIG_USB_EMULATION AND UMOCKDEV_FOUND AND UMOCKDEV_WRAPPER)
  add_executable(test_protocol ${PROJECT_SOURCE_DIR}/tests/usb/usb_test_main.cpp
                               test_fault_matrix.cpp test_nightly_regression.cpp
                               test_track_latency.cpp)
  target_include_directories(test_protocol PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # ypsrig_usb_testbed is defined by tests/usb (configured after this folder).
  target_link_libraries(test_protocol PRIVATE ypsrig_usb_testbed ypsrig::rig GTest::gtest
                                              GTest::gmock ypsrig::build_flags)
  target_compile_definitions(test_protocol PRIVATE
    YPSRIG_USB_SKIP_CODE=${YPSRIG_PROTOCOL_SKIP_CODE}
    YPSRIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    YPSRIG_EXE="$<TARGET_FILE:ypsrig>"
    YPSRIG_NIGHTLY_DIR="${YPSRIG_NIGHTLY_DIR}")
  add_dependencies(test_protocol ypsrig)
  foreach(row ${YPSRIG_FAULT_ROWS})
    add_test(NAME protocol.faults.${row}
             COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_protocol>
                     --gtest_filter=FaultMatrix.${row})
    set_tests_properties(protocol.faults.${row} PROPERTIES
      LABELS "protocol;nightly" SKIP_RETURN_CODE ${YPSRIG_PROTOCOL_SKIP_CODE} TIMEOUT 30
      # Real time on loopback: never two protocol tests at once (ctest -j).
      RESOURCE_LOCK ypsrig_protocol
      ENVIRONMENT_MODIFICATION "${YPSRIG_UMOCKDEV_SANITIZER_ENV}")
  endforeach()
  # Issue 13, item 18: one late reply at the shipped map's 500 ms timeout, three delays.
  add_test(NAME protocol.faults.ModbusLateReplyAtTheMapsTimeout
           COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_protocol>
                   --gtest_filter=Delays/ModbusLateReplyAtTheMapsTimeout.*)
  set_tests_properties(protocol.faults.ModbusLateReplyAtTheMapsTimeout PROPERTIES
    LABELS "protocol;nightly" SKIP_RETURN_CODE ${YPSRIG_PROTOCOL_SKIP_CODE} TIMEOUT 90
    RESOURCE_LOCK ypsrig_protocol
    ENVIRONMENT_MODIFICATION "${YPSRIG_UMOCKDEV_SANITIZER_ENV}")
  add_test(NAME protocol.track_latency
           COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_protocol>
                   --gtest_filter=TrackLatency.*)
  # A latency in real time: it runs alone (beside the Chromium station test
  # under ASan on 2 cores its p95 once went 3.5 ms past its bound).
  set_tests_properties(protocol.track_latency PROPERTIES
    LABELS "protocol;nightly" SKIP_RETURN_CODE ${YPSRIG_PROTOCOL_SKIP_CODE} TIMEOUT 60
    RUN_SERIAL TRUE RESOURCE_LOCK ypsrig_protocol
    ENVIRONMENT_MODIFICATION "${YPSRIG_UMOCKDEV_SANITIZER_ENV}")
  add_test(NAME protocol.nightly_regression
           COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_protocol>
                   --gtest_filter=NightlyRegression.*)
  set_tests_properties(protocol.nightly_regression PROPERTIES
    LABELS "protocol;nightly" SKIP_RETURN_CODE ${YPSRIG_PROTOCOL_SKIP_CODE} TIMEOUT 120
    RESOURCE_LOCK ypsrig_protocol
    ENVIRONMENT_MODIFICATION "${YPSRIG_UMOCKDEV_SANITIZER_ENV}")
else()
  foreach(name ${YPSRIG_FAULT_ROWS})
    list(APPEND YPSRIG_PROTOCOL_TESTS faults.${name})
  endforeach()
  foreach(name ${YPSRIG_PROTOCOL_TESTS} nightly_regression track_latency)
    add_test(NAME protocol.${name}
             COMMAND sh -c "echo 'umockdev (umockdev-wrapper, libumockdev-dev) missing or YPSRIG_USB_EMULATION off: SKIPPED'; exit ${YPSRIG_PROTOCOL_SKIP_CODE}")
    set_tests_properties(protocol.${name} PROPERTIES
      LABELS "protocol;nightly" SKIP_RETURN_CODE ${YPSRIG_PROTOCOL_SKIP_CODE})
  endforeach()
endif()

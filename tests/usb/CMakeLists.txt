# Emulated USB capture board: the real libusb driver (UsbLink, UsbCcdArray)
# against UsbBoardEmulator, presented by umockdev's in-process ioctl handler.
# These tests must run under umockdev-wrapper (LD_PRELOAD); without umockdev
# they are registered anyway and report SKIPPED (exit code 77), never passed.
set(YPSRIG_USB_SKIP_CODE 77)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
option(YPSRIG_USB_EMULATION "Build and run the emulated USB board tests (needs umockdev)" ON)

# `threads`: umockdev's worker thread and the emulator, run under TSan (scripts/test).
set_property(DIRECTORY APPEND PROPERTY LABELS threads)

# One ctest entry per gtest suite, so a fault shows up by name in ctest.
set(YPSRIG_USB_SUITES UsbLinkEmulated UsbCcdArrayCapture UsbCcdArrayFaults Usb/LinearCcdArrayContract)

if(YPSRIG_USB_EMULATION AND UMOCKDEV_FOUND AND UMOCKDEV_WRAPPER)
  add_library(ypsrig_usb_testbed STATIC umockdev_board.cpp)
  target_include_directories(ypsrig_usb_testbed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(ypsrig_usb_testbed PUBLIC ypsrig::drivers PkgConfig::UMOCKDEV
                                           PRIVATE ypsrig::build_flags)

  file(GLOB YPSRIG_USB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
  add_executable(test_usb_emulated usb_test_main.cpp ${YPSRIG_USB_TEST_SOURCES})
  target_link_libraries(test_usb_emulated PRIVATE ypsrig_usb_testbed ypsrig::drivers GTest::gtest
                                                  GTest::gmock ypsrig::build_flags)
  target_compile_definitions(test_usb_emulated PRIVATE
    YPSRIG_USB_SKIP_CODE=${YPSRIG_USB_SKIP_CODE})
  add_dependencies(ypsrig_threaded_tests test_usb_emulated)
  foreach(suite ${YPSRIG_USB_SUITES})
    string(REPLACE "/" "." name ${suite})
    # "Suite.*" for plain suites, "Prefix/Suite/*" for typed instantiations.
    add_test(NAME usb_emulated.${name}
             COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:test_usb_emulated>
                     --gtest_filter=${suite}.*:${suite}/*)
    set_tests_properties(usb_emulated.${name} PROPERTIES
      LABELS usb SKIP_RETURN_CODE ${YPSRIG_USB_SKIP_CODE} TIMEOUT 60
      ENVIRONMENT_MODIFICATION "${YPSRIG_UMOCKDEV_SANITIZER_ENV}")
  endforeach()

  # Transport benchmark (run by bench/usb_capture_rate.sh under the wrapper).
  if(YPSRIG_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/usb/bench_usb_capture.cpp)
    add_executable(bench_usb_capture ${PROJECT_SOURCE_DIR}/bench/usb/bench_usb_capture.cpp)
    target_link_libraries(bench_usb_capture PRIVATE ypsrig_usb_testbed ypsrig::drivers ypsrig::build_flags)
  endif()
else()
  foreach(suite ${YPSRIG_USB_SUITES})
    string(REPLACE "/" "." name ${suite})
    add_test(NAME usb_emulated.${name}
             COMMAND sh -c "echo 'umockdev (umockdev-wrapper, libumockdev-dev) missing or YPSRIG_USB_EMULATION off: SKIPPED'; exit ${YPSRIG_USB_SKIP_CODE}")
    set_tests_properties(usb_emulated.${name} PROPERTIES
      LABELS usb SKIP_RETURN_CODE ${YPSRIG_USB_SKIP_CODE})
  endforeach()
endif()

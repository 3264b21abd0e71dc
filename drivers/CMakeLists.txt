# ypsrig::drivers — hardware interfaces (drivers/include/ypsrig/drivers/) and
# their implementations: sim/ (the simulated world), modbus/ (libmodbus),
# usb/ (libusb). Real drivers never include anything from sim/.
file(GLOB_RECURSE YPSRIG_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(YPSRIG_DRIVERS_SOURCES)
  add_library(ypsrig_drivers STATIC ${YPSRIG_DRIVERS_SOURCES})
  add_library(ypsrig::drivers ALIAS ypsrig_drivers)
  target_include_directories(ypsrig_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(ypsrig_drivers PUBLIC ypsrig::foundation ypsrig::solver Threads::Threads
                                       PRIVATE PkgConfig::LIBMODBUS PkgConfig::LIBUSB fmt::fmt
                                               ypsrig::build_flags)
endif()

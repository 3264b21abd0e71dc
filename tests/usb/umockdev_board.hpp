// EmulatedUsbBus — presents UsbBoardEmulator instances to an unmodified
// libusb through umockdev: a UMockdevTestbed with one sysfs USB device per
// board, and an in-process ioctl handler (UMockdevIoctlBase "handle-ioctl")
// that serves the usbfs ioctls libusb makes (SUBMITURB, REAPURBNDELAY,
// DISCARDURB, CLAIM/RELEASEINTERFACE, CLEAR_HALT, GET_CAPABILITIES, ...) from
// the board's state machine.
//
// Only works inside `umockdev-wrapper` (LD_PRELOAD of libumockdev-preload);
// in_mock_environment() tells, and tests skip without it.
//
// What this relies on (umockdev 0.17 / libusb 1.0.26, found here):
// - umockdev_in_mock_environment() is false unless a testbed exists, and it
//   caches its first answer: in_mock_environment() asks with one alive.
// - umockdev_ioctl_data_resolve() loads the client's memory and replaces the
//   pointer in the parent with the local copy; changes go back on
//   umockdev_ioctl_client_complete(). A URB handed over by set_ptr() in the
//   REAP argument takes its resolved buffer back with it.
// - DISCARDURB's argument is the URB address itself; libusb discards on every
//   timeout or cancel and then reaps the URB with status -ENOENT.
// - Without BULK_SCATTER_GATHER in GET_CAPABILITIES libusb splits a 22 kB
//   frame into several URBs.
// - On a disconnect, pending URBs must be reaped with -ENODEV (libusb:
//   LIBUSB_TRANSFER_NO_DEVICE); a REAP that only fails with ENODEV leaves
//   libusb's transfers pending.
//
// Lifetime: create the bus and its boards before any libusb context that
// should see them, and destroy every libusb handle before the bus. The ioctl
// handler runs on umockdev's worker thread; the emulator is thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ypsrig/drivers/sim/usb_board_emulator.hpp"

namespace ypsrig::emulation {

struct UrbCounters {
  std::uint64_t submitted = 0;
  std::uint64_t reaped = 0;
  std::uint64_t discarded = 0;
  int max_pending_bulk = 0;  // most bulk URBs queued at once (transfers in flight)
};

class EmulatedUsbBus {
 public:
  static bool in_mock_environment();

  EmulatedUsbBus();
  ~EmulatedUsbBus();
  EmulatedUsbBus(const EmulatedUsbBus&) = delete;
  EmulatedUsbBus& operator=(const EmulatedUsbBus&) = delete;

  // Adds a board on bus 1 (addresses 1, 2, ...). `board` must outlive the bus.
  void add_board(drivers::sim::UsbBoardEmulator& board, std::uint16_t vid, std::uint16_t pid);
  UrbCounters counters(std::size_t board_index = 0) const;

  struct Device;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ypsrig::emulation

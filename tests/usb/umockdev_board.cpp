#include "umockdev_board.hpp"

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <deque>
#include <mutex>
#include <stdexcept>

#include "ypsrig/foundation/little_endian.hpp"

namespace ypsrig::emulation {
namespace {

using drivers::sim::UsbBulkStatus;

// A URB the host submitted and has not reaped yet, with umockdev's local
// copies of the urb struct and its buffer (synced back to the client when the
// URB is handed over by a REAP).
struct Urb {
  UMockdevIoctlData* urb = nullptr;     // owns a ref
  UMockdevIoctlData* buffer = nullptr;  // owns a ref; null for 0-length buffers
  usbdevfs_urb* fields() const { return reinterpret_cast<usbdevfs_urb*>(urb->data); }
};

void release(Urb& u) {
  if (u.buffer != nullptr) g_object_unref(u.buffer);
  if (u.urb != nullptr) g_object_unref(u.urb);
  u = {};
}

}  // namespace

struct EmulatedUsbBus::Device {
  drivers::sim::UsbBoardEmulator* board = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  std::string devnode;
  std::deque<Urb> waiting;  // bulk IN URBs with no data yet (NAK)
  std::deque<Urb> done;     // completed, to be reaped in order
  mutable std::mutex mu;    // counters only: the lists live on umockdev's worker thread
  // Held by the worker for each whole ioctl and by ~EmulatedUsbBus before it
  // releases the lists: the hand-over of the lists to the main thread.
  std::mutex io_mu;
  UrbCounters counters;

  void complete(Urb u, int status, std::size_t actual) {
    u.fields()->status = status;
    u.fields()->actual_length = static_cast<int>(actual);
    done.push_back(u);
  }

  // Gives a bulk IN URB to the board: completes it, or leaves it waiting.
  bool try_bulk(Urb& u) {
    usbdevfs_urb* f = u.fields();
    auto reply = board->bulk_in(f->endpoint, static_cast<std::size_t>(f->buffer_length));
    switch (reply.status) {
      case UsbBulkStatus::kNothing:
        return false;
      case UsbBulkStatus::kData:
        std::memcpy(u.buffer->data, reply.data.data(), reply.data.size());
        complete(u, 0, reply.data.size());
        return true;
      case UsbBulkStatus::kStall:
        complete(u, -EPIPE, 0);
        return true;
      case UsbBulkStatus::kNoDevice:
        complete(u, -ENODEV, 0);
        return true;
      case UsbBulkStatus::kOverflow:
        complete(u, -EOVERFLOW, 0);
        return true;
    }
    return false;
  }

  void submit_control(Urb u) {
    usbdevfs_urb* f = u.fields();
    const std::uint8_t* b = u.buffer->data;
    // The setup packet's wValue, wIndex, wLength are little-endian (USB 2.0, 9.3).
    drivers::sim::UsbSetup s{b[0], b[1], little_endian::load<std::uint16_t>(b + 2),
                             little_endian::load<std::uint16_t>(b + 4),
                             little_endian::load<std::uint16_t>(b + 6)};
    const bool in = (s.request_type & 0x80) != 0;
    const std::size_t room = static_cast<std::size_t>(f->buffer_length) - 8;
    std::span<const std::uint8_t> out;
    if (!in) out = {b + 8, std::min<std::size_t>(s.length, room)};
    auto reply = board->control(s, out);
    if (reply.no_device) return complete(u, -ENODEV, 0);
    if (reply.stall) return complete(u, -EPIPE, 0);
    if (!in) return complete(u, 0, out.size());
    const std::size_t n = std::min({reply.data.size(), room, std::size_t{s.length}});
    std::memcpy(u.buffer->data + 8, reply.data.data(), n);
    complete(u, 0, n);
  }

  gboolean handle(UMockdevIoctlClient* client) {
    const unsigned long request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    auto ok = [&] { umockdev_ioctl_client_complete(client, 0, 0); };
    auto err = [&](int e) { umockdev_ioctl_client_complete(client, -1, e); };
    const bool connected = board->connected();

    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(std::uint32_t), nullptr);
        // Without BULK_SCATTER_GATHER / NO_PACKET_SIZE_LIM libusb splits a
        // frame into 16 KiB URBs.
        const std::uint32_t caps = USBDEVFS_CAP_BULK_SCATTER_GATHER |
                                   USBDEVFS_CAP_BULK_CONTINUATION |
                                   USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                                   USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        std::memcpy(d->data, &caps, sizeof caps);
        ok();
        g_object_unref(d);
        return TRUE;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_SETCONFIGURATION:
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
        if (!connected) return err(ENODEV), TRUE;
        ok();
        return TRUE;
      case USBDEVFS_CLEAR_HALT: {
        if (!connected) return err(ENODEV), TRUE;
        UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(unsigned int), nullptr);
        unsigned int ep = 0;
        std::memcpy(&ep, d->data, sizeof ep);
        g_object_unref(d);
        if (board->clear_halt(static_cast<std::uint8_t>(ep))) {
          ok();
        } else {
          err(EINVAL);
        }
        return TRUE;
      }
      case USBDEVFS_SUBMITURB: {
        if (!connected) return err(ENODEV), TRUE;
        Urb u;
        u.urb = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
        const int len = u.fields()->buffer_length;
        if (len > 0) {
          u.buffer = umockdev_ioctl_data_resolve(u.urb, offsetof(usbdevfs_urb, buffer),
                                                 static_cast<gsize>(len), nullptr);
        }
        {
          std::lock_guard lock(mu);
          ++counters.submitted;
        }
        const unsigned char type = u.fields()->type;
        if (type == USBDEVFS_URB_TYPE_CONTROL && len >= 8 && u.buffer != nullptr) {
          submit_control(u);
        } else if (type == USBDEVFS_URB_TYPE_BULK && (u.fields()->endpoint & 0x80) != 0 &&
                   u.buffer != nullptr) {
          if (!try_bulk(u)) waiting.push_back(u);
          std::lock_guard lock(mu);
          counters.max_pending_bulk =
              std::max(counters.max_pending_bulk, static_cast<int>(waiting.size() + done.size()));
        } else {
          release(u);
          err(EINVAL);  // this board has no OUT, interrupt or iso endpoints
          return TRUE;
        }
        ok();
        return TRUE;
      }
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: {
        // The board may have data now for URBs that were waiting (oldest first).
        while (!waiting.empty()) {
          if (!connected) {
            complete(waiting.front(), -ENODEV, 0);
          } else if (!try_bulk(waiting.front())) {
            break;
          }
          waiting.pop_front();
        }
        if (done.empty()) {
          err(connected ? EAGAIN : ENODEV);
          return TRUE;
        }
        Urb u = done.front();
        done.pop_front();
        UMockdevIoctlData* slot = umockdev_ioctl_data_resolve(arg, 0, sizeof(void*), nullptr);
        umockdev_ioctl_data_set_ptr(slot, 0, u.urb);
        ok();
        g_object_unref(slot);
        release(u);
        std::lock_guard lock(mu);
        ++counters.reaped;
        return TRUE;
      }
      case USBDEVFS_DISCARDURB: {
        // The argument is the client's URB address itself.
        unsigned long addr = 0;
        std::memcpy(&addr, arg->data, sizeof addr);
        for (auto it = waiting.begin(); it != waiting.end(); ++it) {
          if (it->urb->client_addr == addr) {
            Urb u = *it;
            waiting.erase(it);
            board->bulk_cancelled(u.fields()->endpoint);
            complete(u, -ENOENT, 0);
            ok();
            std::lock_guard lock(mu);
            ++counters.discarded;
            return TRUE;
          }
        }
        err(EINVAL);  // already completed: libusb then reaps it normally
        return TRUE;
      }
      default:
        return FALSE;
    }
  }

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    auto* d = static_cast<Device*>(self);
    std::lock_guard lock(d->io_mu);
    return d->handle(client);
  }
};

struct EmulatedUsbBus::Impl {
  UMockdevTestbed* testbed = nullptr;
  std::vector<std::unique_ptr<Device>> devices;
};

bool EmulatedUsbBus::in_mock_environment() {
  // umockdev only answers true while a testbed exists (it checks where /sys
  // leads), and caches the answer: ask with one alive.
  UMockdevTestbed* probe = umockdev_testbed_new();
  const bool mocked = umockdev_in_mock_environment() != FALSE;
  g_object_unref(probe);
  return mocked;
}

EmulatedUsbBus::EmulatedUsbBus() : impl_(std::make_unique<Impl>()) {
  impl_->testbed = umockdev_testbed_new();
  if (impl_->testbed == nullptr) throw std::runtime_error("umockdev_testbed_new failed");
}

EmulatedUsbBus::~EmulatedUsbBus() {
  for (auto& d : impl_->devices) {
    umockdev_testbed_detach_ioctl(impl_->testbed, d->devnode.c_str(), nullptr);
  }
  for (auto& d : impl_->devices) {
    std::lock_guard lock(d->io_mu);
    for (auto& u : d->waiting) release(u);
    for (auto& u : d->done) release(u);
    g_object_unref(d->handler);
  }
  g_object_unref(impl_->testbed);
}

void EmulatedUsbBus::add_board(drivers::sim::UsbBoardEmulator& board, std::uint16_t vid,
                               std::uint16_t pid) {
  auto d = std::make_unique<Device>();
  d->board = &board;
  const int address = static_cast<int>(impl_->devices.size()) + 1;
  char node[64];
  std::snprintf(node, sizeof node, "/dev/bus/usb/001/%03d", address);
  d->devnode = node;
  d->handler = umockdev_ioctl_base_new();
  g_signal_connect(d->handler, "handle-ioctl", G_CALLBACK(&Device::on_ioctl), d.get());
  GError* error = nullptr;
  // Attach before the device appears, so libusb can open it as soon as it sees it.
  if (!umockdev_testbed_attach_ioctl(impl_->testbed, node, d->handler, &error)) {
    std::string m = error ? error->message : "unknown";
    g_clear_error(&error);
    throw std::runtime_error("umockdev_testbed_attach_ioctl: " + m);
  }
  std::string hex;
  for (std::uint8_t b : board.descriptors(vid, pid)) {
    char two[3];
    std::snprintf(two, sizeof two, "%02x", b);
    hex += two;
  }
  char record[2048];
  std::snprintf(record, sizeof record,
                "P: /devices/ypsrig/usb1/1-%d\n"
                "N: bus/usb/001/%03d\n"
                "E: SUBSYSTEM=usb\n"
                "E: DEVTYPE=usb_device\n"
                "E: DRIVER=usb\n"
                "E: BUSNUM=001\n"
                "E: DEVNUM=%03d\n"
                "E: DEVNAME=%s\n"
                "A: busnum=1\\n\n"
                "A: devnum=%d\\n\n"
                "A: speed=480\\n\n"
                "A: bConfigurationValue=1\\n\n"
                "H: descriptors=%s\n",
                address, address, address, node, address, hex.c_str());
  if (!umockdev_testbed_add_from_string(impl_->testbed, record, &error)) {
    std::string m = error ? error->message : "unknown";
    g_clear_error(&error);
    throw std::runtime_error("umockdev_testbed_add_from_string: " + m);
  }
  impl_->devices.push_back(std::move(d));
}

UrbCounters EmulatedUsbBus::counters(std::size_t board_index) const {
  const Device& d = *impl_->devices.at(board_index);
  std::lock_guard lock(d.mu);
  return d.counters;
}

}  // namespace ypsrig::emulation

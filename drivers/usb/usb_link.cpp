#include "ypsrig/drivers/usb/usb_link.hpp"

#include <libusb.h>

#include <algorithm>
#include <cstdio>
#include <deque>

namespace ypsrig::drivers::usb {
namespace {

using Clock = std::chrono::steady_clock;

std::string hex(unsigned v, int width) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*x", width, v);
  return buf;
}

std::string ep_name(std::uint8_t endpoint) {
  return "ep " + hex(endpoint, 2);
}

ErrorCode code_of(int libusb_error) {
  switch (libusb_error) {
    case LIBUSB_ERROR_TIMEOUT:
      return ErrorCode::kTimeout;
    case LIBUSB_ERROR_PIPE:
      return ErrorCode::kDevice;
    case LIBUSB_ERROR_NO_DEVICE:
      return ErrorCode::kDisconnected;
    case LIBUSB_ERROR_OVERFLOW:
      return ErrorCode::kProtocol;
    default:
      return ErrorCode::kIo;
  }
}

// libusb_transfer_status -> libusb_error, so both paths share one mapping.
int error_of(libusb_transfer_status s) {
  switch (s) {
    case LIBUSB_TRANSFER_COMPLETED:
      return LIBUSB_SUCCESS;
    case LIBUSB_TRANSFER_TIMED_OUT:
      return LIBUSB_ERROR_TIMEOUT;
    case LIBUSB_TRANSFER_STALL:
      return LIBUSB_ERROR_PIPE;
    case LIBUSB_TRANSFER_NO_DEVICE:
      return LIBUSB_ERROR_NO_DEVICE;
    case LIBUSB_TRANSFER_OVERFLOW:
      return LIBUSB_ERROR_OVERFLOW;
    case LIBUSB_TRANSFER_CANCELLED:
      return LIBUSB_ERROR_INTERRUPTED;
    case LIBUSB_TRANSFER_ERROR:
      break;
  }
  return LIBUSB_ERROR_IO;
}

int to_int_ms(Milliseconds t) {
  return static_cast<int>(std::clamp<Milliseconds::rep>(t.count(), 1, 600'000));
}

}  // namespace

struct UsbLink::Impl {
  UsbLinkOptions options;
  libusb_context* ctx = nullptr;
  libusb_device_handle* handle = nullptr;
  bool claimed = false;
  bool disconnected = false;
  std::string serial;

  struct Slot {
    Impl* impl = nullptr;
    libusb_transfer* transfer = nullptr;
    std::vector<std::uint8_t> buffer;
    bool in_flight = false;
  };
  std::vector<std::unique_ptr<Slot>> slots;
  std::deque<Slot*> ready;  // completed, in completion order
  bool streaming = false;
  int in_flight = 0;
  UsbStreamStats stats;

  ~Impl() {
    stop_stream();
    if (handle != nullptr) {
      if (claimed && !disconnected) libusb_release_interface(handle, options.interface_number);
      libusb_close(handle);
    }
    if (ctx != nullptr) libusb_exit(ctx);
  }

  Error error(int libusb_error, const std::string& what, const std::string& where) {
    const ErrorCode code = code_of(libusb_error);
    if (code == ErrorCode::kDisconnected) disconnected = true;
    std::string message = what + ": " + libusb_error_name(libusb_error);
    if (code == ErrorCode::kDevice) message += " (endpoint stalled)";
    const bool retryable = code == ErrorCode::kTimeout || code == ErrorCode::kDevice;
    return Error{code, std::move(message), retryable, options.device_name, where};
  }

  Error gone(const std::string& where) const {
    return Error{ErrorCode::kDisconnected, "device was disconnected; open it again", false,
                 options.device_name, where};
  }

  static void LIBUSB_CALL on_transfer(libusb_transfer* t) {
    auto* slot = static_cast<Slot*>(t->user_data);
    slot->in_flight = false;
    --slot->impl->in_flight;
    slot->impl->ready.push_back(slot);
  }

  Result<void> submit(Slot& s) {
    const int r = libusb_submit_transfer(s.transfer);
    if (r != 0)
      return fail(error(r, "submitting a stream transfer", ep_name(s.transfer->endpoint)));
    s.in_flight = true;
    ++in_flight;
    stats.max_in_flight = std::max(stats.max_in_flight, in_flight);
    return {};
  }

  // Handles libusb events for at most `budget`.
  void pump(Clock::duration budget) {
    const auto us = std::chrono::duration_cast<std::chrono::microseconds>(budget).count();
    timeval tv{static_cast<time_t>(us / 1'000'000), static_cast<suseconds_t>(us % 1'000'000)};
    const int r = libusb_handle_events_timeout_completed(ctx, &tv, nullptr);
    if (r == LIBUSB_ERROR_NO_DEVICE) disconnected = true;
  }

  void stop_stream() {
    streaming = false;
    for (auto& s : slots) {
      if (s->in_flight) libusb_cancel_transfer(s->transfer);
    }
    // Cancellation completes through the event loop; bounded so a dead
    // device cannot hang the caller.
    const auto deadline = Clock::now() + std::chrono::seconds(1);
    while (in_flight > 0 && Clock::now() < deadline) pump(std::chrono::milliseconds(10));
    ready.clear();
    if (in_flight > 0) {
      // libusb still owns these; freeing them would be a use-after-free.
      for (auto& s : slots) {
        if (s->in_flight) static_cast<void>(s.release());
      }
    }
    for (auto& s : slots) {
      if (s) libusb_free_transfer(s->transfer);
    }
    slots.clear();
    in_flight = 0;
  }
};

UsbLink::UsbLink(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
UsbLink::~UsbLink() = default;

Result<std::unique_ptr<UsbLink>> UsbLink::open(const UsbLinkOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  const std::string id = hex(options.vid, 4) + ":" + hex(options.pid, 4);
  auto open_error = [&](std::string message) {
    return fail(Error{ErrorCode::kIo, std::move(message), true, options.device_name, "open " + id});
  };
  if (const int r = libusb_init(&impl->ctx); r != 0) {
    impl->ctx = nullptr;
    return open_error(std::string("libusb_init failed: ") + libusb_error_name(r));
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(impl->ctx, &list);
  if (n < 0)
    return open_error(std::string("cannot list USB devices: ") +
                      libusb_error_name(static_cast<int>(n)));
  std::string seen;
  int last_error = 0;
  for (ssize_t i = 0; i < n && impl->handle == nullptr; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
    if (d.idVendor != options.vid || d.idProduct != options.pid) continue;
    libusb_device_handle* h = nullptr;
    if (const int r = libusb_open(list[i], &h); r != 0) {
      last_error = r;
      continue;
    }
    std::string serial;
    if (d.iSerialNumber != 0) {
      unsigned char buf[128] = {};
      const int len = libusb_get_string_descriptor_ascii(h, d.iSerialNumber, buf, sizeof buf);
      if (len > 0) serial.assign(reinterpret_cast<const char*>(buf), static_cast<std::size_t>(len));
    }
    if (!options.serial.empty() && serial != options.serial) {
      seen += (seen.empty() ? "" : ", ") + (serial.empty() ? std::string("(no serial)") : serial);
      libusb_close(h);
      continue;
    }
    impl->handle = h;
    impl->serial = serial;
  }
  libusb_free_device_list(list, 1);
  if (impl->handle == nullptr) {
    std::string m = "no USB device " + id;
    if (!options.serial.empty()) m += " with serial '" + options.serial + "'";
    if (!seen.empty()) m += "; found serials: " + seen;
    if (last_error != 0) m += std::string("; open failed: ") + libusb_error_name(last_error);
    return open_error(m);
  }
  if (const int r = libusb_claim_interface(impl->handle, options.interface_number); r != 0) {
    Error e = impl->error(r, "claiming interface " + std::to_string(options.interface_number),
                          "open " + id);
    if (e.code != ErrorCode::kDisconnected) e.code = ErrorCode::kIo;
    return fail(std::move(e));
  }
  impl->claimed = true;
  return std::unique_ptr<UsbLink>(new UsbLink(std::move(impl)));
}

const std::string& UsbLink::serial() const {
  return impl_->serial;
}
const UsbLinkOptions& UsbLink::options() const {
  return impl_->options;
}
bool UsbLink::disconnected() const {
  return impl_->disconnected;
}
bool UsbLink::streaming() const {
  return impl_->streaming;
}
UsbStreamStats UsbLink::stream_stats() const {
  return impl_->stats;
}

Result<std::size_t> UsbLink::control_in(std::uint8_t request_type, std::uint8_t request,
                                        std::uint16_t value, std::uint16_t index,
                                        std::span<std::uint8_t> data, Milliseconds timeout) {
  const std::string where = "ep0 request " + hex(request, 2);
  if (impl_->disconnected) return fail(impl_->gone(where));
  const int r = libusb_control_transfer(
      impl_->handle, request_type | LIBUSB_ENDPOINT_IN, request, value, index, data.data(),
      static_cast<std::uint16_t>(std::min<std::size_t>(data.size(), 0xFFFF)),
      static_cast<unsigned>(to_int_ms(timeout)));
  if (r < 0) return fail(impl_->error(r, "control IN request " + hex(request, 2), where));
  return static_cast<std::size_t>(r);
}

Result<void> UsbLink::control_out(std::uint8_t request_type, std::uint8_t request,
                                  std::uint16_t value, std::uint16_t index,
                                  std::span<const std::uint8_t> data, Milliseconds timeout) {
  const std::string where = "ep0 request " + hex(request, 2);
  if (impl_->disconnected) return fail(impl_->gone(where));
  // libusb takes a non-const buffer for both directions; an OUT stage only reads it.
  std::vector<std::uint8_t> copy(data.begin(), data.end());
  const int r = libusb_control_transfer(impl_->handle, request_type & 0x7F, request, value, index,
                                        copy.data(), static_cast<std::uint16_t>(copy.size()),
                                        static_cast<unsigned>(to_int_ms(timeout)));
  if (r < 0) return fail(impl_->error(r, "control OUT request " + hex(request, 2), where));
  if (static_cast<std::size_t>(r) != data.size()) {
    return fail(Error{ErrorCode::kProtocol,
                      "control OUT request " + hex(request, 2) + " took " + std::to_string(r) +
                          " of " + std::to_string(data.size()) + " bytes",
                      false, impl_->options.device_name, where});
  }
  return {};
}

Result<std::size_t> UsbLink::bulk_in(std::uint8_t endpoint, std::span<std::uint8_t> data,
                                     Milliseconds timeout) {
  if (impl_->disconnected) return fail(impl_->gone(ep_name(endpoint)));
  int transferred = 0;
  const int r = libusb_bulk_transfer(impl_->handle, endpoint | LIBUSB_ENDPOINT_IN, data.data(),
                                     static_cast<int>(data.size()), &transferred,
                                     static_cast<unsigned>(to_int_ms(timeout)));
  if (r < 0) return fail(impl_->error(r, "bulk IN", ep_name(endpoint)));
  return static_cast<std::size_t>(transferred);
}

Result<void> UsbLink::clear_halt(std::uint8_t endpoint) {
  if (impl_->disconnected) return fail(impl_->gone(ep_name(endpoint)));
  const int r = libusb_clear_halt(impl_->handle, endpoint);
  if (r < 0) return fail(impl_->error(r, "clearing the halt", ep_name(endpoint)));
  return {};
}

Result<void> UsbLink::start_stream(std::uint8_t endpoint, std::size_t transfer_bytes,
                                   int in_flight) {
  if (impl_->disconnected) return fail(impl_->gone(ep_name(endpoint)));
  if (impl_->streaming || !impl_->slots.empty()) {
    return fail(Error{ErrorCode::kState, "a stream is already running", false,
                      impl_->options.device_name, ep_name(endpoint)});
  }
  if (in_flight < 1 || transfer_bytes == 0) {
    return fail(Error{ErrorCode::kInvalidArgument,
                      "stream needs >= 1 transfer of > 0 bytes, got " + std::to_string(in_flight) +
                          " of " + std::to_string(transfer_bytes),
                      false, impl_->options.device_name, ep_name(endpoint)});
  }
  impl_->stats = {};
  for (int i = 0; i < in_flight; ++i) {
    auto s = std::make_unique<Impl::Slot>();
    s->impl = impl_.get();
    s->buffer.resize(transfer_bytes);
    s->transfer = libusb_alloc_transfer(0);
    // Timeout 0: a stream transfer waits for data as long as the stream runs;
    // read_stream() applies the caller's timeout.
    libusb_fill_bulk_transfer(s->transfer, impl_->handle, endpoint | LIBUSB_ENDPOINT_IN,
                              s->buffer.data(), static_cast<int>(transfer_bytes),
                              &Impl::on_transfer, s.get(), 0);
    impl_->slots.push_back(std::move(s));
  }
  impl_->streaming = true;
  for (auto& s : impl_->slots) {
    if (auto ok = impl_->submit(*s); !ok) {
      impl_->stop_stream();
      return ok;
    }
  }
  return {};
}

Result<std::size_t> UsbLink::read_stream(std::vector<std::uint8_t>& out, Milliseconds timeout) {
  Impl& m = *impl_;
  if (!m.streaming) {
    if (m.disconnected) return fail(m.gone("stream"));
    return fail(
        Error{ErrorCode::kState, "no stream is running", false, m.options.device_name, "stream"});
  }
  const auto deadline = Clock::now() + timeout;
  while (m.ready.empty()) {
    const auto left = deadline - Clock::now();
    if (left <= Clock::duration::zero()) {
      return fail(
          Error{ErrorCode::kTimeout,
                "no stream transfer completed within " + std::to_string(timeout.count()) + " ms",
                true, m.options.device_name, ep_name(m.slots.front()->transfer->endpoint)});
    }
    m.pump(left);
  }
  Impl::Slot* s = m.ready.front();
  m.ready.pop_front();
  libusb_transfer* t = s->transfer;
  if (t->status != LIBUSB_TRANSFER_COMPLETED) {
    Error e = m.error(error_of(t->status), "stream transfer", ep_name(t->endpoint));
    m.stop_stream();
    return fail(std::move(e));
  }
  ++m.stats.completed;
  out.assign(s->buffer.begin(), s->buffer.begin() + t->actual_length);
  if (auto ok = m.submit(*s); !ok) {
    m.stop_stream();
    return fail(ok.error());
  }
  return out.size();
}

void UsbLink::stop_stream() {
  impl_->stop_stream();
}

}  // namespace ypsrig::drivers::usb

#include "ypsrig/drivers/usb/usb_ccd_array.hpp"

#include <algorithm>

namespace ypsrig::drivers {
namespace {

using std::chrono::duration_cast;
using std::chrono::milliseconds;
using usb::Request;

// libusb timeouts are whole milliseconds; never 0 (that means "forever").
milliseconds to_ms(Nanoseconds t) {
  return std::max(milliseconds(1), duration_cast<milliseconds>(t + std::chrono::microseconds(999)));
}

constexpr Microseconds kMaxIntegration{std::chrono::seconds(1)};

}  // namespace

UsbCcdArray::UsbCcdArray(UsbCcdArrayOptions options, Clock& clock)
    : options_(std::move(options)), clock_(clock), integration_(options_.integration) {}

UsbCcdArray::~UsbCcdArray() {
  if (link_ && !link_->disconnected()) {
    if (streaming_) link_->stop_stream();
    // Leave the board idle; nothing to report from a destructor.
    static_cast<void>(vendor_out(Request::kStop, 0, {}));
  }
}

std::string UsbCcdArray::name() const {
  std::string n = "usb ccd board";
  if (!options_.link.serial.empty()) n += " " + options_.link.serial;
  return n;
}

IntegrationLimits UsbCcdArray::integration_limits() const {
  return {Microseconds(usb::kMinIntegrationUs), kMaxIntegration};
}

std::uint16_t UsbCcdArray::full_scale() const {
  const int bits = state() == LifecycleState::kUnconfigured ? 16 : identity_.adc_bits;
  return static_cast<std::uint16_t>((1u << bits) - 1u);
}

Error UsbCcdArray::with_device(Error e) const {
  e.device = name();
  return e;
}

Result<void> UsbCcdArray::require(LifecycleState s, const char* call) const {
  if (state() == s) return {};
  return fail(state_error(name(), call, state(), to_string(s)));
}

Result<void> UsbCcdArray::require_link(const char* call) const {
  if (link_ && link_->disconnected()) {
    return fail(
        Error{ErrorCode::kDisconnected,
              std::string(call) + ": the board was disconnected; cleanup() and configure() again",
              false, name(), "usb"});
  }
  return {};
}

Result<void> UsbCcdArray::vendor_out(Request r, std::uint16_t value,
                                     std::span<const std::uint8_t> data) {
  auto ok = link_->control_out(usb::kRequestTypeOut, static_cast<std::uint8_t>(r), value,
                               options_.link.interface_number, data, options_.control_timeout);
  if (!ok) return fail(with_device(ok.error()));
  return {};
}

Result<std::vector<std::uint8_t>> UsbCcdArray::vendor_in(Request r, std::size_t length) {
  std::vector<std::uint8_t> buf(length);
  auto n = link_->control_in(usb::kRequestTypeIn, static_cast<std::uint8_t>(r), 0,
                             options_.link.interface_number, buf, options_.control_timeout);
  if (!n) return fail(with_device(n.error()));
  buf.resize(*n);
  return buf;
}

Result<void> UsbCcdArray::send_timing(Microseconds t) {
  const auto payload =
      usb::encode_timing({static_cast<std::uint32_t>(t.count()), options_.master_clock_hz});
  auto ok = vendor_out(Request::kSetTiming, 0, payload);
  if (!ok && ok.error().code == ErrorCode::kDevice) {
    // The board STALLed: ask it why (GET_STATUS names the reason).
    Error e = ok.error();
    if (auto st = vendor_in(Request::kGetStatus, usb::kStatusBytes); st) {
      if (auto s = usb::decode_status(*st); s) {
        e.message += std::string("; board says: ") + usb::to_string(s->last_error);
      }
    }
    e.where = "SET_TIMING integration_us=" + std::to_string(t.count()) +
              " master_clock_hz=" + std::to_string(options_.master_clock_hz);
    return fail(std::move(e));
  }
  return ok;
}

Result<void> UsbCcdArray::arm(std::uint16_t frames) {
  auto ok = vendor_out(Request::kArm, frames, {});
  if (ok || ok.error().code != ErrorCode::kDevice) return ok;
  // Refused: most likely still acquiring after an aborted capture. STOP, then once more.
  if (auto stop = vendor_out(Request::kStop, 0, {}); !stop) return stop;
  return vendor_out(Request::kArm, frames, {});
}

Result<void> UsbCcdArray::on_configure() {
  clock_offset_.reset();  // a (re)connected board: its clock may have restarted
  last_ts_us_ = 0;
  usb::UsbLinkOptions lo = options_.link;
  lo.device_name = name();
  auto link = usb::UsbLink::open(lo);
  if (!link) return fail(link.error());
  link_ = std::move(*link);
  auto give_up = [this](Error e) {
    link_.reset();
    return fail(std::move(e));
  };

  auto raw = vendor_in(Request::kIdentify, usb::kIdentityBytes);
  if (!raw) return give_up(raw.error());
  auto id = usb::decode_identity(*raw);
  if (!id) return give_up(with_device(id.error()));
  if (auto valid = usb::validate_identity(*id); !valid) return give_up(with_device(valid.error()));
  if (id->units != options_.expected_units ||
      id->elements_per_line != static_cast<std::uint16_t>(options_.geometry.raw_elements)) {
    return give_up(Error{ErrorCode::kProtocol,
                         "board reports " + std::to_string(id->units) + " units of " +
                             std::to_string(id->elements_per_line) + " elements, expected " +
                             std::to_string(options_.expected_units) + " of " +
                             std::to_string(options_.geometry.raw_elements),
                         false, name(), "IDENTIFY"});
  }
  identity_ = *id;
  frame_geometry_ = {id->units, id->elements_per_line, id->header_bytes};
  buffer_.resize(usb::transfer_bytes(frame_geometry_));
  // A previous run may have left it acquiring.
  if (auto ok = vendor_out(Request::kStop, 0, {}); !ok) return give_up(ok.error());
  if (auto ok = send_timing(integration_); !ok) return give_up(ok.error());
  stats_ = {};
  have_sequence_ = false;
  return {};
}

Result<void> UsbCcdArray::on_activate() {
  return require_link("activate");
}

Result<void> UsbCcdArray::on_deactivate() {
  if (auto ok = require_link("deactivate"); !ok) return ok;
  if (streaming_) {
    link_->stop_stream();
    streaming_ = false;
  }
  return vendor_out(Request::kStop, 0, {});
}

Result<void> UsbCcdArray::on_cleanup() {
  link_.reset();
  return {};
}

Result<void> UsbCcdArray::set_integration_time(Microseconds t) {
  if (state() == LifecycleState::kUnconfigured) {
    return fail(state_error(name(), "set_integration_time", state(), "kConfigured or kActive"));
  }
  if (streaming_) {
    return fail(Error{ErrorCode::kState, "set_integration_time while streaming", false, name(),
                      "integration"});
  }
  const IntegrationLimits lim = integration_limits();
  if (t < lim.min || t > lim.max) {
    return fail(Error{ErrorCode::kInvalidArgument,
                      "integration time " + std::to_string(t.count()) + " us outside " +
                          std::to_string(lim.min.count()) + ".." + std::to_string(lim.max.count()) +
                          " us",
                      false, name(), "integration"});
  }
  if (auto ok = require_link("set_integration_time"); !ok) return ok;
  if (auto ok = send_timing(t); !ok) return ok;
  integration_ = t;
  return {};
}

void UsbCcdArray::count_defect(const Error& e) {
  ++stats_.frames_discarded;
  if (e.where == usb::to_string(usb::FrameDefect::kBadCrc)) {
    ++stats_.crc_errors;
  } else if (e.where == usb::to_string(usb::FrameDefect::kShort)) {
    ++stats_.short_frames;
  } else {
    ++stats_.malformed_frames;
  }
}

Result<LineSet> UsbCcdArray::accept(std::span<const std::uint8_t> frame,
                                    std::uint64_t discarded_before) {
  auto h = usb::decode_frame(frame, frame_geometry_, &samples_);
  if (!h) return fail(with_device(h.error()));
  LineSet set;
  // Unwrap the 32-bit board counter against the last one seen.
  std::uint64_t seq = h->sequence;
  if (have_sequence_) {
    const auto step =
        static_cast<std::uint32_t>(h->sequence - static_cast<std::uint32_t>(last_sequence_));
    seq = last_sequence_ + step;
    // Frames this capture discarded and frames the board says it dropped
    // are accounted for; anything beyond is lost in transport.
    const std::uint64_t explained = 1 + discarded_before + h->dropped_count;
    if (step > explained) {
      set.flags |= kLineSetSequenceGap;
      stats_.frames_lost += step - explained;
    }
  }
  have_sequence_ = true;
  last_sequence_ = seq;
  // The clock offset's lower bound from this frame (header: Timestamps).
  if (h->timestamp_us < last_ts_us_) clock_offset_.reset();  // the device clock went back
  last_ts_us_ = h->timestamp_us;
  const Nanoseconds device_start = Microseconds(h->timestamp_us);
  const Nanoseconds bound = trigger_time_ - device_start;
  if (!clock_offset_ || bound > *clock_offset_) clock_offset_ = bound;
  if ((h->flags & usb::kFrameSaturated) != 0) set.flags |= kLineSetSaturated;
  if ((h->flags & (usb::kFrameOverrun | usb::kFrameDropped)) != 0) set.flags |= kLineSetOverrun;
  stats_.frames_dropped_by_board += h->dropped_count;
  set.sequence = seq;
  set.integration = Microseconds(h->integration_us);
  set.timestamp = std::min(device_start + *clock_offset_ + set.integration, clock_.now());
  const std::size_t n = frame_geometry_.elements_per_line;
  set.lines.resize(frame_geometry_.units);
  for (std::size_t u = 0; u < set.lines.size(); ++u) {
    set.lines[u].assign(samples_.begin() + static_cast<std::ptrdiff_t>(u * n),
                        samples_.begin() + static_cast<std::ptrdiff_t>((u + 1) * n));
  }
  ++stats_.sets_delivered;
  return set;
}

Result<LineSet> UsbCcdArray::capture(Nanoseconds timeout) {
  if (auto r = begin_capture(timeout); !r) return fail(r.error());
  return finish_capture();
}

Result<void> UsbCcdArray::trigger() {
  // Stamp before TRIGGER: the exposure starts after this.
  trigger_time_ = clock_.now();
  if (auto ok = arm(1); !ok) return ok;
  return vendor_out(Request::kTrigger, 0, {});
}

Result<void> UsbCcdArray::on_begin_capture(Nanoseconds) {
  if (auto ok = require_link("capture"); !ok) return ok;
  if (streaming_)
    return fail(Error{ErrorCode::kState, "capture while streaming", false, name(), "capture"});
  return trigger();
}

Result<LineSet> UsbCcdArray::on_finish_capture(Nanoseconds timeout) {
  std::uint64_t discarded = 0;
  int stalls = 0;
  // The first frame within `timeout` of the trigger (the host computed in
  // between); a re-exposure gets the whole timeout again.
  Nanoseconds wait = std::max(Nanoseconds(std::chrono::milliseconds(1)),
                              timeout - (clock_.now() - trigger_time_));
  for (;;) {
    auto n = link_->bulk_in(usb::kFrameEndpoint, buffer_, to_ms(wait));
    if (!n) {
      const Error& e = n.error();
      if (e.code == ErrorCode::kDevice && stalls < options_.max_stall_retries) {
        ++stalls;
        if (auto ok = link_->clear_halt(usb::kFrameEndpoint); !ok)
          return fail(with_device(ok.error()));
        ++stats_.stalls_cleared;
        continue;  // the frame is still queued on the board
      }
      if (e.code == ErrorCode::kTimeout) ++stats_.timeouts;
      // Resynchronise: the board may still hold an exposure for us.
      if (e.code != ErrorCode::kDisconnected) static_cast<void>(vendor_out(Request::kStop, 0, {}));
      return fail(with_device(e));
    }
    auto set = accept(std::span<const std::uint8_t>(buffer_.data(), *n), discarded);
    if (set) return set;
    count_defect(set.error());
    ++discarded;
    if (discarded > static_cast<std::uint64_t>(options_.max_frame_retries))
      return fail(set.error());
    // The board sent its one frame; expose again.
    if (auto ok = trigger(); !ok) return fail(ok.error());
    wait = timeout;
  }
}

Result<void> UsbCcdArray::start_stream() {
  if (auto ok = require(LifecycleState::kActive, "start_stream"); !ok) return ok;
  if (auto ok = require_link("start_stream"); !ok) return ok;
  if (streaming_)
    return fail(Error{ErrorCode::kState, "already streaming", false, name(), "stream"});
  trigger_time_ = clock_.now();
  if (auto ok = arm(0); !ok) return ok;
  if (auto ok = link_->start_stream(usb::kFrameEndpoint, buffer_.size(), options_.stream_transfers);
      !ok) {
    static_cast<void>(vendor_out(Request::kStop, 0, {}));
    return fail(with_device(ok.error()));
  }
  if (auto ok = vendor_out(Request::kTrigger, 0, {}); !ok) {
    link_->stop_stream();
    return ok;
  }
  streaming_ = true;
  return {};
}

Result<LineSet> UsbCcdArray::next(Nanoseconds timeout) {
  if (!streaming_)
    return fail(Error{ErrorCode::kState, "next() without a stream", false, name(), "stream"});
  std::uint64_t discarded = 0;
  int stalls = 0;
  for (;;) {
    auto n = link_->read_stream(stream_buffer_, to_ms(timeout));
    if (!n) {
      const Error& e = n.error();
      if (e.code == ErrorCode::kDevice && stalls < options_.max_stall_retries) {
        // The stall ended the link's stream; the board is still free-running.
        ++stalls;
        if (auto ok = link_->clear_halt(usb::kFrameEndpoint); !ok) {
          streaming_ = false;
          return fail(with_device(ok.error()));
        }
        ++stats_.stalls_cleared;
        if (auto ok =
                link_->start_stream(usb::kFrameEndpoint, buffer_.size(), options_.stream_transfers);
            !ok) {
          streaming_ = false;
          return fail(with_device(ok.error()));
        }
        continue;
      }
      if (e.code == ErrorCode::kTimeout) ++stats_.timeouts;
      if (!link_->streaming()) {
        // A failed transfer ended the stream: leave the board idle too.
        streaming_ = false;
        if (e.code != ErrorCode::kDisconnected)
          static_cast<void>(vendor_out(Request::kStop, 0, {}));
      }
      return fail(with_device(e));
    }
    auto set = accept(std::span<const std::uint8_t>(stream_buffer_.data(), *n), discarded);
    if (set) return set;
    count_defect(set.error());
    if (++discarded > static_cast<std::uint64_t>(options_.max_frame_retries))
      return fail(set.error());
  }
}

Result<void> UsbCcdArray::stop_stream() {
  if (!streaming_) return {};
  link_->stop_stream();
  streaming_ = false;
  if (auto ok = require_link("stop_stream"); !ok) return ok;
  return vendor_out(Request::kStop, 0, {});
}

}  // namespace ypsrig::drivers

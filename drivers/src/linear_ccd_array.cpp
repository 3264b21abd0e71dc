#include "ypsrig/drivers/linear_ccd_array.hpp"

namespace ypsrig::drivers {

Result<void> LinearCcdArray::begin_capture(Nanoseconds timeout) {
  if (state() != LifecycleState::kActive)
    return fail(state_error(name(), "capture", state(), "active"));
  if (begun_)
    return fail(Error{ErrorCode::kState, "begin_capture while a capture is begun", false, name(),
                      "capture"});
  if (auto r = on_begin_capture(timeout); !r) return r;
  begun_ = timeout;
  return {};
}

Result<LineSet> LinearCcdArray::finish_capture() {
  if (!begun_)
    return fail(Error{ErrorCode::kState, "finish_capture without begin_capture", false, name(),
                      "capture"});
  const Nanoseconds timeout = *begun_;
  begun_.reset();
  return on_finish_capture(timeout);
}

}  // namespace ypsrig::drivers

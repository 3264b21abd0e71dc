// ypsrig::Result<T> — the one expected-style result type of the project
// (foundation: every module uses it; it depends on nothing of ours).
//
// Device, I/O and numerical calls return Result<T>: either a value or an Error
// with a code, whether retrying may help, and where it happened. g++ 12 has
// std::expected only under C++23 and clang 14 (used for fuzzing) cannot compile
// libstdc++'s <expected>, so this is a small variant-based equivalent. The
// interface mirrors std::expected so that a later switch is mechanical.
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace ypsrig {

enum class ErrorCode {
  kInvalidArgument,  // caller passed something outside the documented domain
  kIllConditioned,   // numerics: geometry or data cannot determine the answer
  kNotConverged,     // an iterative solver stopped without meeting its tolerance
  kNotVisible,       // a point is outside a unit's field of view
  kTimeout,          // a device did not answer in time
  kIo,               // file or transport failure
  kProtocol,         // a peer answered with something the protocol forbids
  kDevice,           // the device reported a fault (alarm, exception reply)
  kDisconnected,     // the device went away
  kState,            // the call is not allowed in the object's current lifecycle state
  kAborted,          // the operation was cancelled on request
};

const char* to_string(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInvalidArgument;
  std::string message;     // human-readable, names the value and what was expected
  bool retryable = false;  // true when the same call may succeed later (transient)
  std::string device;      // e.g. "stage axis x", "ccd board", "" for pure math
  std::string where;       // register, endpoint, file:line, parameter name

  std::string describe() const;
};

template <typename E>
struct Unexpected {
  E error;
};

inline Unexpected<Error> fail(Error e) {
  return {std::move(e)};
}
inline Unexpected<Error> fail(ErrorCode code, std::string message, bool retryable = false) {
  return {Error{code, std::move(message), retryable, {}, {}}};
}

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value)
      : v_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit like expected
  Result(Unexpected<Error> e) : v_(std::in_place_index<1>, std::move(e.error)) {}  // NOLINT

  bool has_value() const { return v_.index() == 0; }
  explicit operator bool() const { return has_value(); }
  // Precondition: has_value(). Violations are programming errors.
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  // Precondition: !has_value().
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Unexpected<Error> e) : error_(std::move(e.error)), ok_(false) {}  // NOLINT
  bool has_value() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

}  // namespace ypsrig

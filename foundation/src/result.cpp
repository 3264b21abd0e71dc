#include "ypsrig/foundation/result.hpp"

namespace ypsrig {

const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid argument";
    case ErrorCode::kIllConditioned:
      return "ill-conditioned";
    case ErrorCode::kNotConverged:
      return "not converged";
    case ErrorCode::kNotVisible:
      return "not visible";
    case ErrorCode::kTimeout:
      return "timeout";
    case ErrorCode::kIo:
      return "i/o error";
    case ErrorCode::kProtocol:
      return "protocol error";
    case ErrorCode::kDevice:
      return "device fault";
    case ErrorCode::kDisconnected:
      return "disconnected";
    case ErrorCode::kState:
      return "wrong state";
    case ErrorCode::kAborted:
      return "aborted";
  }
  return "unknown";
}

std::string Error::describe() const {
  std::string s = to_string(code);
  if (!device.empty()) s += " [" + device + "]";
  if (!where.empty()) s += " at " + where;
  if (!message.empty()) s += ": " + message;
  if (retryable) s += " (retryable)";
  return s;
}

}  // namespace ypsrig

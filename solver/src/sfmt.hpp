// printf-style formatting for solver messages (g++ 12 has no <format>; the
// solver takes no fmt dependency). Internal to the solver.
#pragma once

#include <cstdio>
#include <string>

namespace ypsrig::solver::detail {

template <typename... A>
std::string sfmt(const char* f, A... a) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, a...);
  return buf;
}

}  // namespace ypsrig::solver::detail

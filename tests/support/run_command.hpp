// Running a command line from a test: its exit code and its output (stdout
// and stderr together). For tests that drive the real `ypsrig` binary.
#pragma once

#include <sys/wait.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

namespace ypsrig::testing {

struct CommandRun {
  int code = -1;  // exit status; -1 if the command did not exit normally
  std::string output;
};

// `cmd` runs under /bin/sh; append "2>&1" to capture stderr too.
inline CommandRun run_shell(const std::string& cmd) {
  CommandRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// `ypsrig args`, stdout and stderr captured.
inline CommandRun run_ypsrig(const std::string& args) {
  return run_shell(std::string(YPSRIG_EXE) + " " + args + " 2>&1");
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The first group of `re` in `file` (a child's output, read again every
// 10 ms) as a number, e.g. the port a server printed; 0 after `patience`.
inline int wait_for_number(const std::filesystem::path& file, const std::regex& re,
                           std::chrono::milliseconds patience) {
  const auto end = std::chrono::steady_clock::now() + patience;
  while (std::chrono::steady_clock::now() < end) {
    std::smatch m;
    const std::string out = slurp(file);
    if (std::regex_search(out, m, re)) return std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return 0;
}

}  // namespace ypsrig::testing

// Running a command line from a test: its exit code and its output (stdout
// and stderr together). For tests that drive the real `ypsrig` binary.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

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

}  // namespace ypsrig::testing

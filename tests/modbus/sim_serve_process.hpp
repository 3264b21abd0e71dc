// `ypsrig sim serve` as a child process on a free loopback port, for the
// protocol-level tests of this folder: a Child with its stdout on a pipe
// (SIGTERM, then SIGKILL, on destruction), Serve (the server, its port
// parsed from its first line) and a control link for the fault registers.
#pragma once

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "ypsrig/drivers/modbus/modbus_link.hpp"

namespace sim_serve {

namespace mb = ypsrig::drivers::modbus;
using namespace std::chrono_literals;

inline const std::string kSource = YPSRIG_SOURCE_DIR;
inline const std::string kRig = kSource + "/fixtures/rigs/sim.yaml";
inline constexpr double kSpeedup = 5.0;  // simulated seconds per real second in the server

// A child process with its stdout on a pipe; SIGTERM (then SIGKILL) on destruction.
class Child {
 public:
  explicit Child(std::vector<std::string> argv) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      execvp(args[0], args.data());
      _exit(127);
    }
    close(out[1]);
    fd_ = out[0];
  }
  ~Child() { stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // One line of stdout, or "" after `timeout`.
  std::string read_line(std::chrono::milliseconds timeout) {
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      char c;
      if (read(fd_, &c, 1) != 1) break;
      if (c == '\n') return line;
      line += c;
    }
    return line;
  }
  // Exit status after `sig` (SIGTERM by default), -1 if it had to be killed.
  int stop(int sig = SIGTERM) {
    if (pid_ <= 0) return -1;
    kill(pid_, sig);
    int status = 0;
    for (int i = 0; i < 400; ++i) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        if (fd_ >= 0) close(fd_);
        fd_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(5ms);
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return -1;
  }
  void kill_hard() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
};

inline bool have(const std::string& program) {  // on the usual PATH
  for (const char* dir : {"/usr/bin/", "/bin/", "/usr/local/bin/"})
    if (std::filesystem::exists(std::string(dir) + program)) return true;
  return false;
}

// `ypsrig sim serve` on a free port (or `port`); the chosen port is printed.
struct Serve {
  explicit Serve(const std::string& map, int listen_port = 0, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {YPSRIG_EXE,
                                     "sim",
                                     "serve",
                                     "--rig",
                                     kRig,
                                     "--map",
                                     map,
                                     "--listen",
                                     "127.0.0.1:" + std::to_string(listen_port),
                                     "--speedup",
                                     std::to_string(kSpeedup)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    child = std::make_unique<Child>(argv);
    const std::string line = child->read_line(5000ms);
    std::smatch m;
    static const std::regex re("listening on 127\\.0\\.0\\.1:([0-9]+)");
    if (std::regex_search(line, m, re)) this->port = std::stoi(m[1]);
    std::printf("sim serve (%s): %s\n", map.c_str(), line.c_str());
  }
  std::unique_ptr<Child> child;
  int port = 0;
};

inline mb::LinkConfig control_link(int port) {
  mb::LinkConfig c;
  c.endpoint = mb::TcpEndpoint{"127.0.0.1", port};
  c.response_timeout = 3000ms;  // waits out a late reply the server is giving someone else
  c.device = "fault control";
  return c;
}

}  // namespace sim_serve

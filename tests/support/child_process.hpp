// ChildProcess — a program started by a test (fork + execv) whose standard
// streams the test chooses: `in_child` runs in the child before exec (dup2
// the fds it wants). The child starts with no signal blocked (the test
// runner's mask must not leak into it: `ypsrig run` takes its stop signals
// with its own sigwait thread). SIGKILLed and reaped when dropped.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace ypsrig::testing {

class ChildProcess {
 public:
  ChildProcess(std::vector<std::string> argv, const std::function<void()>& in_child) {
    pid_ = ::fork();
    if (pid_ == 0) {
      in_child();
      sigset_t none;
      sigemptyset(&none);
      ::sigprocmask(SIG_SETMASK, &none, nullptr);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  // stdout and stderr into `output` (created or truncated).
  ChildProcess(std::vector<std::string> argv, const std::filesystem::path& output)
      : ChildProcess(std::move(argv), [&output] {
          const int fd = ::open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
          if (fd >= 0) {
            ::dup2(fd, STDOUT_FILENO);
            ::dup2(fd, STDERR_FILENO);
            ::close(fd);
          }
        }) {}
  ~ChildProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // The exit code (128 + N when killed by signal N), or nullopt if it is
  // still running after `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() > end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return std::nullopt;
  }

 private:
  pid_t pid_ = -1;
};

}  // namespace ypsrig::testing

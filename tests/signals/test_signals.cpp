// SIGINT and SIGTERM to `ypsrig run` during a move and during a capture, as
// the hardware sees them: the stage and the LEDs are Modbus devices served by
// `ypsrig sim serve --events FILE` (a separate process), which writes down
// when each stop command and each LED write arrived (CLOCK_MONOTONIC, the
// clock this test reads when it sends the signal). Each test checks: the
// stop command came, every LED is off, the journal's run is ABORTED, the
// poses committed before the signal are kept; and prints the time from the
// signal to the safe state (stop received and LEDs off). The distribution
// over many trials: bench/signal_to_safe.sh.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/child_process.hpp"
#include "support/paths.hpp"
#include "support/run_command.hpp"
#include "support/served_modbus_rig.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

using ypsrig::test::kSourceDir;
const std::string kFixtures = kSourceDir + "/fixtures";

// The safe state must follow the signal within a stage poll and a capture
// (target 200 ms, measured by bench/signal_to_safe.sh); this bound is 5x that
// for sanitizer builds on a loaded machine, and still well below the 2.8 s
// move the signal interrupts, so a stop noticed only when the move ends fails.
constexpr auto kSafeBound = 1000ms;
// Upper bounds of the waits for the run to reach the moment of the signal
// and to end after it; a run that does not get there fails the test.
constexpr auto kReachTimeout = 20s;
constexpr auto kExitTimeout = 20s;
// Into the long move before the signal: the stage is mid-way (2.8 s move).
constexpr auto kIntoMove = 300ms;

using Process = ypsrig::testing::ChildProcess;

// One line of `ypsrig sim serve --events`.
struct Event {
  std::int64_t t_ns = 0;
  std::string kind;  // move, home, stop, leds
  int value = 0;     // axis, or LEDs lit after the write
};

std::vector<Event> read_events(const fs::path& file) {
  std::vector<Event> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    Event e;
    if (s >> e.t_ns >> e.kind >> e.value) out.push_back(e);
  }
  return out;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

enum class Phase { kMove, kCapture };

// "SIGINT", "SIGTERM", ... (glibc's abbreviation).
std::string signal_name(int sig) {
  return std::string("SIG") + sigabbrev_np(sig);
}

// The procedure: home, then a measure step whose first two poses are near
// home, the third at the end of a 280 mm x travel (2.8 s at the simulated
// stage's 100 mm/s), the fourth close by; teardown switches the LEDs off.
// The move signal comes during the third pose's move, the capture signal
// during the second pose's first lit capture.
constexpr const char* kProcedure = R"(procedure: signal-to-safe
version: 1
setup:
  - {name: home, home: all}
main:
  - measure:
      name: sweep
      poses: {list: [[10, 0, 0, 0], [10, 0, 0, 5], [290, 0, 0, 5], [290, 10, 0, 5]]}
      limits:
        leds_seen: {min: 0}
teardown:
  - {name: lights-out, leds: off}
)";

std::string rig_text(int port) {
  return ypsrig::testing::served_modbus_rig_text("signal-to-safe", port);
}

class Signals : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("ypsrig_signals_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // The simulator on a free port; returns the port, 0 if it did not start.
  int start_server() {
    server_ = std::make_unique<Process>(
        std::vector<std::string>{YPSRIG_EXE, "sim", "serve", "--rig", kFixtures + "/rigs/sim.yaml",
                                 "--map", "sim", "--listen", "127.0.0.1:0", "--events",
                                 (dir_ / "events").string()},
        dir_ / "serve.out");
    static const std::regex re("listening on 127\\.0\\.0\\.1:([0-9]+)");
    return ypsrig::testing::wait_for_number(dir_ / "serve.out", re, 10s);
  }

  // The pose (1-based) whose move or capture the signal interrupts.
  static std::size_t signal_pose(Phase phase) { return phase == Phase::kMove ? 3 : 2; }

  // Waits for the moment of `phase` at pose signal_pose(phase): the signal is
  // sent then; returns its time, or 0 if the run never got there.
  std::int64_t signal_at(Phase phase, pid_t run, int sig) {
    const auto end = Clock::now() + kReachTimeout;
    while (Clock::now() < end) {
      const auto ev = read_events(dir_ / "events");
      // x (axis 0) moves: home is a separate command, then one per pose.
      const std::size_t pose = signal_pose(phase);
      std::size_t moves = 0, at = 0;
      for (std::size_t i = 0; i < ev.size(); ++i)
        if (ev[i].kind == "move" && ev[i].value == 0 && ++moves == pose) at = i;
      if (moves >= pose) {
        if (phase == Phase::kMove) {
          const auto due = ev[at].t_ns + std::chrono::nanoseconds(kIntoMove).count();
          while (now_ns() < due) std::this_thread::sleep_for(1ms);
          const auto t = now_ns();
          ::kill(run, sig);
          return t;
        }
        // Capture: the first LED lit after the pose's move.
        for (std::size_t i = at; i < ev.size(); ++i)
          if (ev[i].kind == "leds" && ev[i].value > 0) {
            const auto t = now_ns();
            ::kill(run, sig);
            return t;
          }
      }
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    return 0;
  }

  void trial(Phase phase, int sig) {
    const int port = start_server();
    ASSERT_GT(port, 0) << ypsrig::testing::slurp(dir_ / "serve.out");
    std::ofstream(dir_ / "rig.yaml") << rig_text(port);
    std::ofstream(dir_ / "procedure.yaml") << kProcedure;
    Process run({YPSRIG_EXE, "run", (dir_ / "procedure.yaml").string(), "--rig",
                 (dir_ / "rig.yaml").string(), "--out", (dir_ / "out").string(), "--batch",
                 "--serial", "YPS-000001"},
                dir_ / "run.out");
    const std::int64_t t_signal = signal_at(phase, run.pid(), sig);
    ASSERT_GT(t_signal, 0) << "the run never reached the moment of the signal\n"
                           << ypsrig::testing::slurp(dir_ / "run.out");
    const auto code = run.wait(kExitTimeout);
    ASSERT_TRUE(code.has_value()) << "ypsrig run did not end after the signal";
    const std::string out = ypsrig::testing::slurp(dir_ / "run.out");
    EXPECT_EQ(*code, 3) << out;  // kExitAborted
    EXPECT_NE(out.find("outcome=ABORTED"), std::string::npos) << out;

    // What the hardware saw.
    const auto ev = read_events(dir_ / "events");
    std::optional<std::int64_t> t_stop, t_dark;
    int lit_at_signal = 0, moves_before = 0;
    for (const auto& e : ev) {
      if (e.t_ns < t_signal) {
        if (e.kind == "leds") lit_at_signal = e.value;
        if (e.kind == "move" && e.value == 0) ++moves_before;
        continue;
      }
      if (e.kind == "stop" && !t_stop) t_stop = e.t_ns;
      if (e.kind == "leds" && e.value == 0 && !t_dark) t_dark = e.t_ns;
    }
    ASSERT_FALSE(ev.empty());
    ASSERT_TRUE(t_stop) << "no stop command after the signal";
    ASSERT_TRUE(t_dark) << "no LED write leaving every LED off after the signal";
    EXPECT_EQ(ev.back().kind == "leds" ? ev.back().value : 0, 0) << "an LED was left on";
    for (const auto& e : ev) {
      if (e.kind == "leds" && e.t_ns >= std::max(*t_stop, *t_dark)) {
        EXPECT_EQ(e.value, 0) << "an LED came on after the safe state";
      }
    }
    const std::size_t pose = signal_pose(phase);
    EXPECT_EQ(moves_before, static_cast<int>(pose));
    if (phase == Phase::kCapture) {
      EXPECT_GT(lit_at_signal, 0) << "the signal missed the capture";
    }
    const double safe_ms = double(std::max(*t_stop, *t_dark) - t_signal) / 1e6;
    const double stop_ms = double(*t_stop - t_signal) / 1e6;
    const double dark_ms = double(*t_dark - t_signal) / 1e6;
    std::printf("signal_to_safe phase=%s signal=%s safe_ms=%.2f stop_ms=%.2f leds_off_ms=%.2f\n",
                phase == Phase::kMove ? "move" : "capture", signal_name(sig).c_str(), safe_ms,
                stop_ms, dark_ms);
    std::fflush(stdout);
    EXPECT_LT(safe_ms, double(kSafeBound.count()));

    // The journal: the run closed ABORTED, the poses before the signal kept.
    auto journal = ypsrig::rig::journal::Journal::open((dir_ / "out" / "journal.db").string());
    ASSERT_TRUE(journal) << journal.error().describe();
    std::smatch m;
    ASSERT_TRUE(std::regex_search(out, m, std::regex(" run=([0-9]+)"))) << out;
    const auto id = std::stoll(m[1]);
    auto summary = journal->run(id);
    ASSERT_TRUE(summary) << summary.error().describe();
    EXPECT_EQ(summary->outcome, ypsrig::rig::journal::Outcome::kAborted);
    auto poses = journal->poses(id, "sweep", 1);
    ASSERT_TRUE(poses) << poses.error().describe();
    ASSERT_EQ(poses->size(), pose - 1) << "every pose before the interrupted one is kept";
    for (std::size_t i = 0; i < poses->size(); ++i)
      EXPECT_EQ((*poses)[i].index, static_cast<std::int64_t>(i));
    auto steps = journal->steps(id);
    ASSERT_TRUE(steps) << steps.error().describe();
    ASSERT_FALSE(steps->empty());
    EXPECT_EQ(steps->back().step, "lights-out") << "teardown ran";
  }

  fs::path dir_;
  std::unique_ptr<Process> server_;
};

TEST_F(Signals, SigintDuringAMove) {
  trial(Phase::kMove, SIGINT);
}
TEST_F(Signals, SigtermDuringAMove) {
  trial(Phase::kMove, SIGTERM);
}
TEST_F(Signals, SigintDuringACapture) {
  trial(Phase::kCapture, SIGINT);
}
TEST_F(Signals, SigtermDuringACapture) {
  trial(Phase::kCapture, SIGTERM);
}
// The operator's terminal hanging up, and Ctrl-\ (SIGQUIT): the same stop as SIGTERM.
TEST_F(Signals, SighupDuringAMove) {
  trial(Phase::kMove, SIGHUP);
}
TEST_F(Signals, SigquitDuringACapture) {
  trial(Phase::kCapture, SIGQUIT);
}

}  // namespace

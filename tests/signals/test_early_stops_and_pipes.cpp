// `ypsrig run` on the in-process simulated rig, with its standard streams
// and signals as a shell or a hung-up terminal would treat them:
// - a closed pipe on stdout or stderr (`ypsrig run ... | head -1`) never
//   stops the run: the record is written and the exit code is the run's;
// - a stop before the run is recorded (a long field-of-view check, a prompt
//   for the serial) ends the process at once with exit 3 and nothing created.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "support/child_process.hpp"
#include "support/cli_fixture.hpp"
#include "support/paths.hpp"
#include "support/run_command.hpp"
#include "ypsrig/rig/journal/journal.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using ypsrig::testing::ChildProcess;

namespace {

using ypsrig::test::kSourceDir;
const std::string kSimRig = kSourceDir + "/fixtures/rigs/sim.yaml";

// A whole run of kLongProcedure on the sim rig takes ~1 s of real time; this
// bounds it generously for sanitizer builds on a loaded machine.
constexpr auto kRunTimeout = 60s;
// A stop before the run is recorded must end the process at once; this is
// far above a process exit and far below the checks it interrupts (minutes).
constexpr auto kPromptExit = 3s;
// Time for the child to get into its validation or its prompt.
constexpr auto kSettle = 500ms;

// Home, a step of 100 poses (0.3-3 s: the run is still going after its first
// output line), lights off: one line per step on stderr.
constexpr const char* kLongProcedure = R"(procedure: long
version: 1
setup:
  - {name: home, home: all}
main:
  - measure:
      name: sweep
      poses: {grid: {x: {from: -100, to: 100, count: 10}, y: {from: -100, to: 100, count: 10}, z: 60}}
      limits: {leds_seen: {min: 0}}
teardown:
  - {name: lights-out, leds: off}
)";

// Validation that takes seconds (~5 s here): 100 000 random poses (the
// default max_poses) that must each see 9 LEDs, which few draws do, checked
// against the field of view before the run. (12 LEDs, which no draw sees,
// now fails fast: a random plan gives up after 1000 draws with none accepted.)
constexpr const char* kSlowValidation = R"(procedure: slow-validation
version: 1
requires: {min_leds: 9}
main:
  - measure:
      name: hard-to-place
      poses: {random: {count: 100000, seed: 1, inside: field_of_view, x: [-200, 200],
                       y: [-200, 200], z: [0, 200], yaw_deg: [-180, 180]}}
      limits: {leds_seen: {min: 0}}
)";

class EarlyStopsAndPipes : public ypsrig::testing::CliFixture {
 protected:
  std::string file(const std::string& name, const std::string& text) {
    write(name, text);
    return path(name);
  }
  std::vector<std::string> run_args(const std::string& procedure) {
    return {YPSRIG_EXE,
            "run",
            file("procedure.yaml", procedure),
            "--rig",
            kSimRig,
            "--out",
            (dir_ / "out").string()};
  }
  // The journal's run 1 ended PASS and its record was written.
  void expect_recorded_pass() {
    auto j = ypsrig::rig::journal::Journal::open((dir_ / "out" / "journal.db").string());
    ASSERT_TRUE(j) << j.error().describe();
    auto summary = j->run(1);
    ASSERT_TRUE(summary) << summary.error().describe();
    EXPECT_EQ(summary->outcome, ypsrig::rig::journal::Outcome::kPass);
    EXPECT_TRUE(fs::exists(dir_ / "out" / "run-1.json")) << "the record was written";
  }
};

// `ypsrig run ... 2>&1 | head -1`: the reader goes away after the first line.
TEST_F(EarlyStopsAndPipes, APipeClosedAfterTheFirstLineDoesNotStopTheRun) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ChildProcess child(run_args(kLongProcedure), [&] {
    ::dup2(fds[1], STDOUT_FILENO);
    ::dup2(fds[1], STDERR_FILENO);
    ::close(fds[0]);
    ::close(fds[1]);
  });
  ::close(fds[1]);
  std::string first;
  for (char c = 0; ::read(fds[0], &c, 1) == 1 && c != '\n';) first += c;
  ::close(fds[0]);
  EXPECT_FALSE(first.empty()) << "the run printed a line";
  const auto code = child.wait(kRunTimeout);
  ASSERT_TRUE(code.has_value()) << "the run did not end";
  EXPECT_EQ(*code, 0) << "the run's own exit code (PASS), not 141 (SIGPIPE)";
  expect_recorded_pass();
}

// `ypsrig run ... | true`: stdout is closed before the run writes anything.
TEST_F(EarlyStopsAndPipes, AStdoutClosedFromTheStartDoesNotStopTheRun) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  const fs::path err = dir_ / "stderr";
  ChildProcess child(run_args(kLongProcedure), [&] {
    ::dup2(fds[1], STDOUT_FILENO);
    const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, STDERR_FILENO);
    ::close(fd);
    ::close(fds[1]);
  });
  ::close(fds[1]);
  const auto code = child.wait(kRunTimeout);
  ASSERT_TRUE(code.has_value()) << "the run did not end";
  EXPECT_EQ(*code, 0) << ypsrig::testing::slurp(err);
  expect_recorded_pass();
  EXPECT_NE(ypsrig::testing::slurp(err).find("lights-out"), std::string::npos)
      << "progress still went to stderr:\n"
      << ypsrig::testing::slurp(err);
}

// A stop during the pre-run field-of-view check: at once, exit 3, nothing
// created (the check alone would run for minutes).
TEST_F(EarlyStopsAndPipes, AStopDuringValidationEndsAtOnceAndCreatesNothing) {
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig == SIGINT ? "SIGINT" : "SIGTERM");
    auto args = run_args(kSlowValidation);
    args.insert(args.end(), {"--batch", "--serial", "YPS-000001"});
    ChildProcess child(args, dir_ / "run.out");
    std::this_thread::sleep_for(kSettle);
    ASSERT_FALSE(child.wait(0ms).has_value())
        << "validation ended before the signal: " << ypsrig::testing::slurp(dir_ / "run.out");
    const auto t0 = std::chrono::steady_clock::now();
    ::kill(child.pid(), sig);
    const auto code = child.wait(kPromptExit);
    ASSERT_TRUE(code.has_value()) << "still validating after the stop";
    std::printf(
        "stop during validation: exit after %.1f ms\n",
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const std::string out = ypsrig::testing::slurp(dir_ / "run.out");
    EXPECT_EQ(*code, 3) << out;
    EXPECT_NE(out.find("stopped before the run started; nothing was recorded"), std::string::npos)
        << out;
    EXPECT_FALSE(fs::exists(dir_ / "out")) << "nothing is created";
  }
}

// A stop while the operator is asked for the serial (before the run is
// recorded): at once, exit 3, nothing created.
TEST_F(EarlyStopsAndPipes, AStopAtTheSerialPromptEndsAtOnceAndCreatesNothing) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);  // stdin that never answers (the write end stays open)
  const fs::path output = dir_ / "run.out";
  ChildProcess child({YPSRIG_EXE, "run", kSourceDir + "/procedures/acceptance.yaml", "--rig",
                      kSimRig, "--out", (dir_ / "out").string()},
                     [&] {
                       ::dup2(fds[0], STDIN_FILENO);
                       const int fd = ::open(output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
                       ::dup2(fd, STDOUT_FILENO);
                       ::dup2(fd, STDERR_FILENO);
                       ::close(fd);
                       ::close(fds[0]);
                       ::close(fds[1]);
                     });
  ::close(fds[0]);
  std::this_thread::sleep_for(kSettle);
  ::kill(child.pid(), SIGINT);
  const auto code = child.wait(kPromptExit);
  ::close(fds[1]);
  ASSERT_TRUE(code.has_value()) << "still waiting for an answer after the stop";
  const std::string out = ypsrig::testing::slurp(output);
  EXPECT_EQ(*code, 3) << out;
  EXPECT_NE(out.find("serial number"), std::string::npos) << "it was asking: " << out;
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "nothing is created";
}

}  // namespace

// Crash and resume through the real binary: `ypsrig run` (YPSRIG_EXE) on the
// short crash-trial procedure and fixtures/rigs/sim.yaml is killed with
// SIGKILL at a seeded random moment — aimed in turn at every phase (startup,
// setup, the poses of both pose steps, between steps, teardown) — in a third
// of the trials its first resume is killed too; then `--resume last` until
// the run completes. Every trial must end with a final record equal to
// an uninterrupted run's (canonical record, volatile fields blanked). Also:
// the edge cases of the command line (a finished run, an empty journal, the
// WAL of a killed writer). scripts/crash-trials runs more trials.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "support/run_command.hpp"
#include "test_resume_util.hpp"

extern char** environ;

namespace ypsrig::rig::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kTrials = 20;
constexpr int kMaxResumes = 4;  // a run needs one; the rest is margin for a slow machine

// Where a trial's first kill aims: the moment a step of the run has begun (as
// its journal shows), plus a seeded random delay of up to `spread` times the
// uninterrupted run's wall time ("": from the start of the process). Trial i
// takes target i mod 7, so every phase is hit: startup, setup (with its
// poses), between steps, the poses of main, teardown.
struct Target {
  const char* step;
  double spread;
};
constexpr Target kTargets[] = {{"", 0.4},       {"home", 0.0},      {"registration", 0.3},
                               {"settle", 0.0}, {"accuracy", 0.05}, {"teardown-check", 0.02},
                               {"park", 0.0}};

// `ypsrig run` as a child process, stdout+stderr to `log`.
pid_t spawn_run(const fs::path& out, bool resume, const fs::path& log) {
  std::vector<std::string> args = {YPSRIG_EXE, "run",           kCrashProcedure,   "--rig",
                                   kSimRig,    "--calibration", kCrashCalibration, "--batch",
                                   "--out",    out.string()};
  if (resume) {
    args.push_back("--resume");
    args.push_back("last");
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, YPSRIG_EXE, &fa, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

// Exit code, -1 if killed.
int wait_for(pid_t pid) {
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// True once step `step` of the journal's newest run has begun. Read-only, so
// that watching the run does not write to its journal.
bool step_begun(const fs::path& db, const char* step) {
  sqlite3* h = nullptr;
  bool begun = false;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(
            h, "SELECT count(*) FROM steps WHERE step=? AND run_id=(SELECT max(id) FROM runs)", -1,
            &s, nullptr) == SQLITE_OK) {
      sqlite3_bind_text(s, 1, step, -1, SQLITE_STATIC);
      begun = sqlite3_step(s) == SQLITE_ROW && sqlite3_column_int(s, 0) > 0;
    }
    sqlite3_finalize(s);
  }
  sqlite3_close(h);
  return begun;
}

// Kills the child with SIGKILL `delay` after step `step` began ("" = after
// `delay`) unless it exits first; true if killed.
bool kill_when(pid_t pid, const fs::path& db, const char* step, Clock::duration delay) {
  const auto give_up = Clock::now() + std::chrono::seconds(60);
  int st = 0;
  bool armed = *step == 0;
  auto end = Clock::now() + delay;
  while (Clock::now() < give_up) {
    if (::waitpid(pid, &st, WNOHANG) == pid) return false;
    if (!armed && step_begun(db, step)) {
      armed = true;
      end = Clock::now() + delay;
    }
    if (armed && Clock::now() >= end) break;
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  ::kill(pid, SIGKILL);
  wait_for(pid);
  return true;
}

journal::Journal open_journal(const fs::path& out) {
  auto j = journal::Journal::open((out / "journal.db").string());
  if (!j) throw std::runtime_error(j.error().describe());
  return std::move(*j);
}

// Where the killed process was: from what its run journaled.
std::string phase_of_last_run(const fs::path& out) {
  if (!fs::exists(out / "journal.db")) return "startup (no journal yet)";
  auto j = open_journal(out);
  const auto runs = *j.runs();
  if (runs.empty()) return "startup";
  const auto steps = *j.steps(runs.back().id);
  if (steps.empty()) return "startup";
  const std::string& last = steps.back().step;
  const std::string poses = " (" + std::to_string(*j.pose_count(runs.back().id)) + " poses)";
  if (last == "home" || last == "setup-check" || last == "registration") return "setup" + poses;
  if (last == "teardown-check" || last == "park") return "teardown" + poses;
  return "main" + poses;  // settle, accuracy
}

std::string read(const fs::path& p) {
  return ypsrig::testing::slurp(p);
}

class CrashTrials : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-crash-" + std::to_string(::getpid()) + "-" + std::to_string(GetParam()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_P(CrashTrials, KilledAtARandomMomentThenResumedEndsAsAnUninterruptedRun) {
  const int seed = GetParam();
  // The uninterrupted run: its record and its wall time.
  const auto t0 = Clock::now();
  const int ref_code = wait_for(spawn_run(dir_ / "ref", false, dir_ / "ref.log"));
  const auto t_ref = Clock::now() - t0;
  ASSERT_EQ(ref_code, 0) << read(dir_ / "ref.log");
  std::string ref_record;
  {
    auto j = open_journal(dir_ / "ref");
    ref_record = canonical_record(j, 1);
  }

  std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const fs::path out = dir_ / "trial", log = dir_ / "trial.log";
  const int kills = seed % 3 == 0 ? 2 : 1;
  std::string landed;
  for (int k = 0; k < kills; ++k) {
    // The first kill at its target; a second one anywhere in the resume.
    const Target target = k == 0 ? kTargets[(seed - 1) % std::size(kTargets)] : Target{"", 1.0};
    const auto delay =
        std::chrono::duration_cast<Clock::duration>(t_ref * target.spread * uni(rng));
    const bool has_run = fs::exists(out / "journal.db") && !open_journal(out).runs()->empty();
    const pid_t pid = spawn_run(out, has_run, log);
    ASSERT_GT(pid, 0);
    const bool killed = kill_when(pid, out / "journal.db", target.step, delay);
    landed += (landed.empty() ? "" : ", ") + (killed ? "killed in " + phase_of_last_run(out)
                                                     : std::string("ended before the kill"));
  }
  RecordProperty("kills", landed);
  std::cout << "trial " << seed << ": " << landed << "\n";

  // Resume until the run completes.
  journal::RunId last = 0;
  journal::Outcome outcome = journal::Outcome::kRunning;
  for (int r = 0; r <= kMaxResumes; ++r) {
    if (fs::exists(out / "journal.db")) {  // killed before it even made its directory
      auto j = open_journal(out);
      const auto runs = *j.runs();
      if (!runs.empty()) {
        last = runs.back().id;
        outcome = runs.back().outcome;
      }
      if (!runs.empty() && outcome != journal::Outcome::kRunning &&
          outcome != journal::Outcome::kAborted && outcome != journal::Outcome::kError)
        break;
    }
    const bool has_run = last != 0;
    ASSERT_LT(r, kMaxResumes) << "no completion after " << kMaxResumes << " resumes: " << read(log);
    const int code = wait_for(spawn_run(out, has_run, log));
    ASSERT_EQ(code, 0) << read(log);
  }
  EXPECT_EQ(outcome, journal::Outcome::kPass) << read(log);
  auto j = open_journal(out);
  EXPECT_EQ(canonical_record(j, last), ref_record) << "killed in " << landed << "\n" << read(log);
}

INSTANTIATE_TEST_SUITE_P(Seeds, CrashTrials, ::testing::Range(1, kTrials + 1));

// ---- edge cases of the command line ------------------------------------------

class ResumeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-resume-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  ypsrig::testing::CommandRun ypsrig(const std::string& args) const {
    return ypsrig::testing::run_ypsrig("run " + kCrashProcedure + " --rig " + kSimRig +
                                       " --calibration " + kCrashCalibration + " --batch --out " +
                                       (dir_ / "out").string() + " " + args);
  }
  // Waits (bounded: 20 s) until the run spawned as `pid` into `out` has
  // committed a few poses (each pose's transaction appends ~50 kB to the
  // WAL) or has exited; true for the first. `exited` tells the second.
  static bool run_until_posed(pid_t pid, const fs::path& out, bool& exited) {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    bool posed = false;
    exited = false;
    while (!posed && !exited && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      std::error_code ec;
      posed = fs::file_size(out / "journal.db-wal", ec) > 200000 && !ec;
      int st = 0;
      exited = ::waitpid(pid, &st, WNOHANG) == pid;
    }
    return posed;
  }
  // A new run into `out`, killed -9 once it has committed a few poses; false
  // when it ended (or did not start) before.
  bool killed_after_a_few_poses(const fs::path& out) const {
    const pid_t pid = spawn_run(out, false, dir_ / "log");
    if (pid <= 0) return false;
    bool exited = false;
    const bool posed = run_until_posed(pid, out, exited);
    if (!exited) {
      ::kill(pid, SIGKILL);
      wait_for(pid);
    }
    return posed;
  }
  fs::path dir_;
};

TEST_F(ResumeCli, AFinishedRunOrAnEmptyJournalIsRefusedWithTheReason) {
  const auto none = ypsrig("--resume last");
  EXPECT_EQ(none.code, 2) << none.output;
  EXPECT_NE(none.output.find("does not exist: there is nothing to resume"), std::string::npos)
      << none.output;
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "a refused resume creates no journal";
  const auto done = ypsrig("");
  ASSERT_EQ(done.code, 0) << done.output;
  const auto again = ypsrig("--resume 1");
  EXPECT_EQ(again.code, 2) << again.output;
  EXPECT_NE(again.output.find("--resume 1: the run already finished (PASS); nothing to resume"),
            std::string::npos)
      << again.output;
  const auto word = ypsrig("--resume first");
  EXPECT_EQ(word.code, 2);
  EXPECT_NE(word.output.find("expected a run number or 'last'"), std::string::npos);
}

// kill -9 leaves the committed poses in the WAL (not yet checkpointed into
// the database file); the resume reads them there and measures only the rest.
TEST_F(ResumeCli, AKilledWritersWalIsReadByTheResume) {
  const fs::path out = dir_ / "out", wal = out / "journal.db-wal";
  ASSERT_TRUE(killed_after_a_few_poses(out))
      << "the run ended before it was killed: " << read(dir_ / "log");
  ASSERT_GT(fs::file_size(wal), 0u) << "the poses are in the WAL";
  const auto resumed = ypsrig("--resume 1");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("exact resume"), std::string::npos) << resumed.output;
  auto j = open_journal(out);
  EXPECT_GT(*j.pose_count(1), 0);
  EXPECT_EQ(*j.pose_count(2), 12) << "all of crash-trial.yaml's poses";
}

// The calibration is part of what a resume must keep: another calibration
// file (or none) for the rest of the run is refused, naming both.
TEST_F(ResumeCli, AnotherCalibrationFileIsRefused) {
  const fs::path out = dir_ / "out";
  ASSERT_TRUE(killed_after_a_few_poses(out))
      << "the run ended before it was killed: " << read(dir_ / "log");
  const fs::path other = dir_ / "other-calibration.yaml";
  fs::copy_file(kCrashCalibration, other);
  std::ofstream(other, std::ios::app) << "# recalibrated\n";
  const auto r = ypsrig::testing::run_ypsrig("run " + kCrashProcedure + " --rig " + kSimRig +
                                             " --calibration " + other.string() +
                                             " --batch --out " + out.string() + " --resume 1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--resume 1: the calibration differs from the run's (sha256 "),
            std::string::npos)
      << r.output;
  auto j = open_journal(out);
  EXPECT_EQ(j.runs()->size(), 1u) << "a refused resume records no run";
}

// A run whose process still runs (here: stopped with SIGSTOP, holding its
// lock) is not resumed: two processes would drive the rig. Once the process
// is gone (kill -9), the same resume goes ahead.
TEST_F(ResumeCli, ARunWhoseProcessStillRunsIsNotResumed) {
  const fs::path out = dir_ / "out";
  const pid_t pid = spawn_run(out, false, dir_ / "log");
  ASSERT_GT(pid, 0);
  bool exited = false;
  const bool posed = run_until_posed(pid, out, exited);
  if (!exited) ::kill(pid, SIGSTOP);
  ASSERT_TRUE(posed && !exited) << "the run ended before it was stopped: " << read(dir_ / "log");
  const auto live = ypsrig("--resume 1");
  ::kill(pid, SIGKILL);
  wait_for(pid);
  EXPECT_EQ(live.code, 2) << live.output;
  EXPECT_NE(live.output.find("--resume 1: run 1 is still running"), std::string::npos)
      << live.output;
  const auto resumed = ypsrig("--resume 1");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_FALSE(fs::exists(out / "journal.db.run-1.lock")) << "the killed run's lock is cleared";
  EXPECT_FALSE(fs::exists(out / "journal.db.run-2.lock")) << "a finished run leaves none";
}

}  // namespace
}  // namespace ypsrig::rig::testing

// `ypsrig run` end to end on the simulated rig: the shipped acceptance
// procedure PASSes for a calibrated sensor, FAILs (exit 1) with the right
// measurements failing when the sensor model is wrong, and refuses bad
// input (exit 2) before anything moves.
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "support/paths.hpp"
#include "support/run_command.hpp"
#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/report_loader.hpp"

namespace {

namespace fs = std::filesystem;
using ypsrig::test::kSourceDir;

using Run = ypsrig::testing::CommandRun;
using ypsrig::testing::slurp;

Run ypsrig(const std::string& args) {
  return ypsrig::testing::run_ypsrig(args);
}

// A shell command line (for job control in a test).
Run ypsrig_sh(const std::string& line) {
  return ypsrig::testing::run_shell("sh -c '" + line + "' 2>&1");
}

class RunCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ypsrig-run-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // sim.yaml with the sequencer's sensor model replaced by the world's
  // as-built sensor: what a calibration would have produced.
  std::string calibrated_rig() {
    std::string rig = slurp(kSourceDir + "/fixtures/rigs/sim.yaml");
    const auto at = rig.find("    sensor: yps-sim-as-built");
    std::istringstream block(rig.substr(at));
    std::ofstream sensor(dir_ / "as-built.yaml");
    for (std::string line; std::getline(block, line);) sensor << line.substr(4) << "\n";
    rig.replace(rig.find("sensor: ../sensors/yps-paper.yaml"),
                std::string("sensor: ../sensors/yps-paper.yaml").size(), "sensor: as-built.yaml");
    rig.replace(rig.find("positions: sim-ceiling-leds.csv"),
                std::string("positions: sim-ceiling-leds.csv").size(),
                "positions: " + kSourceDir + "/fixtures/rigs/sim-ceiling-leds.csv");
    std::ofstream(dir_ / "rig.yaml") << rig;
    return (dir_ / "rig.yaml").string();
  }
  nlohmann::json record(const std::string& output) {
    const auto at = output.find("record=");
    if (at == std::string::npos) return {};
    std::string path = output.substr(at + 7);
    path = path.substr(0, path.find_first_of(" \n"));
    return nlohmann::json::parse(slurp(path));
  }
  // one.yaml: a single pose, the shortest run that measures.
  void write_one_pose_procedure() {
    std::ofstream(dir_ / "one.yaml") << "procedure: one\nversion: 1\nsetup:\n  - home: all\n"
                                        "main:\n  - measure: {poses: {list: [[0, 0, 60, 0]]}}\n";
  }
  fs::path dir_;
};

const std::string kAcceptance = kSourceDir + "/procedures/acceptance.yaml";

TEST_F(RunCli, AcceptanceOfACalibratedSensorPasses) {
  const auto r = ypsrig("run " + kAcceptance + " --rig " + calibrated_rig() +
                        " --serial YPS-000001 --batch --out " + (dir_ / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("outcome=PASS"), std::string::npos) << r.output;
  const auto rec = record(r.output);
  EXPECT_EQ(rec["dut_id"], "YPS-000001");
  EXPECT_EQ(rec["metadata"]["procedure_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(rec["metadata"]["rig_sha256"].get<std::string>().size(), 64u);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "journal.db"));
}

TEST_F(RunCli, AnUncalibratedSensorFailsOnRegistrationAndAccuracy) {
  // sim.yaml measures with the nominal sensor; the world's is built with
  // ~0.1 mm / 0.1 deg errors, which the procedure must catch.
  const auto r = ypsrig("run " + kAcceptance + " --rig " + kSourceDir +
                        "/fixtures/rigs/sim.yaml --serial YPS-000002 --batch --out " +
                        (dir_ / "out").string());
  ASSERT_EQ(r.code, 1) << r.output;
  const auto rec = record(r.output);
  std::map<std::string, std::string> outcome;
  for (const auto& p : rec["phases"])
    for (const auto& m : p["measurements"])
      outcome[p["name"].get<std::string>() + "." + m["name"].get<std::string>()] = m["outcome"];
  EXPECT_EQ(outcome["registration.registration_rms_mm"], "FAIL");
  EXPECT_EQ(outcome["accuracy-low.point_error_mm"], "FAIL");
  EXPECT_EQ(outcome["accuracy-low.leds_seen"], "PASS") << "it still sees the LEDs";
  EXPECT_EQ(outcome["lights-and-dark.dark_level_counts"], "PASS");
}

TEST_F(RunCli, BadInputIsRefusedBeforeAnythingMoves) {
  std::ofstream(dir_ / "far.yaml") << "procedure: far\nversion: 1\nmain:\n"
                                      "  - measure: {poses: {list: [[0, 0, 500, 0]]}}\n";
  const auto r = ypsrig("run " + (dir_ / "far.yaml").string() + " --rig " + kSourceDir +
                        "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("far.yaml:4:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("soft limits [0, 200]"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "no run was started, nothing was created";
}

TEST_F(RunCli, JournalSyncTakesFullOrNormalAndRefusesOtherValues) {
  std::ofstream(dir_ / "one.yaml") << "procedure: one\nversion: 1\nsetup:\n  - home: all\n"
                                      "main:\n  - measure: {poses: {list: [[0, 0, 60, 0]]}}\n";
  const std::string base = "run " + (dir_ / "one.yaml").string() + " --rig " + kSourceDir +
                           "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string();
  for (const char* mode : {"full", "normal"}) {
    const auto r = ypsrig(base + " --journal-sync " + mode);
    EXPECT_EQ(r.code, 0) << mode << "\n" << r.output;
  }
  const auto bad = ypsrig(base + " --journal-sync sometimes");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--journal-sync"), std::string::npos) << bad.output;
}

// --batch asks nothing: a prompt without its answer is refused before the
// run, saying which prompt and which option answers it.
TEST_F(RunCli, BatchPromptWithoutAnswerIsBadInputSayingWhy) {
  const auto r = ypsrig("run " + kAcceptance + " --rig " + kSourceDir +
                        "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("'--serial'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the prompt 'Scan the sensor's serial number' at " + kAcceptance + ":"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("pass --serial SN"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "nothing is created";
}

// A --serial the procedure's serial prompt would refuse is a typing mistake,
// not a unit that failed: exit 2 before anything is recorded.
TEST_F(RunCli, ASerialThatDoesNotMatchThePromptIsBadInput) {
  const auto r =
      ypsrig("run " + kAcceptance + " --rig " + kSourceDir +
             "/fixtures/rigs/sim.yaml --serial YPS-12 --batch --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("got 'YPS-12'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("does not match ^YPS-[0-9]{6}$"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

// Serial, station, operator and answers go into the journal, JSON, HTML and
// CSV: not UTF-8 or with control characters, they are refused first.
TEST_F(RunCli, OperatorTextThatIsNotUtf8OrHasControlCharactersIsRefused) {
  write_one_pose_procedure();
  const std::string base = "run " + (dir_ / "one.yaml").string() + " --rig " + kSourceDir +
                           "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string();
  struct Case {
    const char* option;  // the option and its value, as sh reads it
    const char* why;
  };
  for (const Case& c : {Case{"--serial \"$(printf 'YPS-\\377\\376')\"", "byte 0xff at offset 4"},
                        Case{"--serial \"$(printf 'YPS-\\033[2J')\"", "control character U+001B"},
                        Case{"--station \"$(printf 'line\\t3')\"", "control character U+0009"},
                        Case{"--operator \"$(printf '\\300\\257')\"", "byte 0xc0 at offset 0"},
                        Case{"--answer \"note=$(printf 'a\\nb')\"", "control character U+000A"}}) {
    const auto r = ypsrig(base + " " + c.option);
    EXPECT_EQ(r.code, 2) << c.option << "\n" << r.output;
    EXPECT_NE(r.output.find("printable UTF-8 text (" + std::string(c.why)), std::string::npos)
        << c.option << "\n"
        << r.output;
    EXPECT_EQ(r.output.find('\033'), std::string::npos) << "the message escapes what it quotes";
    EXPECT_FALSE(fs::exists(dir_ / "out")) << c.option;
  }
}

// A run that ended ERROR can be resumed, but only for the same unit.
TEST_F(RunCli, ResumeRefusesAnotherSerial) {
  std::ofstream(dir_ / "slow.yaml")
      << "procedure: slow\nversion: 1\nsetup:\n  - home: all\nmain:\n"
         "  - name: m\n    timeout_s: 2\n    measure: {poses: {list: [[-150, 0, 60, 0], "
         "[150, 0, 60, 0], [-150, 0, 60, 0], [150, 0, 60, 0]]}}\n";
  const std::string base = "run " + (dir_ / "slow.yaml").string() + " --rig " + kSourceDir +
                           "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string();
  const auto first = ypsrig(base + " --serial YPS-111111");
  ASSERT_EQ(first.code, 3) << "ERROR (the step's timeout): " << first.output;
  EXPECT_NE(first.output.find("ypsrig: ERROR 'm': "), std::string::npos)
      << "a batch run says why it did not pass: " << first.output;
  const auto other = ypsrig(base + " --serial YPS-222222 --resume 1");
  EXPECT_EQ(other.code, 2) << other.output;
  EXPECT_NE(other.output.find(
                "--resume 1: the serial differs from the run's (YPS-111111, now YPS-222222)"),
            std::string::npos)
      << other.output;
  const auto none = ypsrig(base + " --resume 1");
  EXPECT_EQ(none.code, 2) << none.output;
  EXPECT_NE(none.output.find("(YPS-111111, now none)"), std::string::npos) << none.output;
  const auto same = ypsrig(base + " --serial YPS-111111 --resume 1");
  EXPECT_EQ(same.output.find("serial differs"), std::string::npos) << same.output;
  EXPECT_NE(same.output.find("poses from the journal"), std::string::npos) << same.output;
}

// A bad --out or --db is bad input (exit 2) and leaves nothing behind.
TEST_F(RunCli, ABadOutOrDbIsBadInputAndCreatesNothing) {
  write_one_pose_procedure();
  std::ofstream(dir_ / "a-file") << "not a folder\n";
  std::ofstream(dir_ / "text.db") << "not a database, but a text file long enough to be read\n";
  fs::create_directories(dir_ / "a-folder");
  const std::string base = "run " + (dir_ / "one.yaml").string() + " --rig " + kSourceDir +
                           "/fixtures/rigs/sim.yaml --batch ";
  const std::string fresh = (dir_ / "fresh" / "out").string();
  struct Case {
    std::string args, expect;
  };
  for (const Case& c : {
           Case{"--out " + (dir_ / "a-file").string(), "'--out'"},
           Case{"--out " + (dir_ / "a-file" / "sub").string(), "'--out'"},
           Case{"--out /proc/ypsrig-no-such/out", "'--out'"},
           Case{"--out " + fresh + " --db " + (dir_ / "a-folder").string(), "it is a folder"},
           Case{"--out " + fresh + " --db /proc/ypsrig-no-such.db", "'--db'"},
           Case{"--out " + fresh + " --db " + (dir_ / "text.db").string(), "'--db'"},
       }) {
    const auto r = ypsrig(base + c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir_ / "fresh")) << c.args << ": nothing is created";
  }
  EXPECT_EQ(slurp((dir_ / "text.db").string()).substr(0, 14), "not a database")
      << "a file that is not a journal is left as it was";
}

TEST_F(RunCli, ResumeLastOnAFreshFolderCreatesNothing) {
  write_one_pose_procedure();
  const auto r =
      ypsrig("run " + (dir_ / "one.yaml").string() + " --rig " + kSourceDir +
             "/fixtures/rigs/sim.yaml --batch --resume last --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("there is nothing to resume"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out")) << "no folder, no journal";
}

// Results on stdout, progress on stderr, both clocks labelled, no colour
// when the output is not a terminal.
TEST_F(RunCli, ResultsGoToStdoutAndLabelledProgressToStderr) {
  std::ofstream(dir_ / "two.yaml") << "procedure: two\nversion: 1\nsetup:\n  - home: all\n"
                                      "main:\n  - measure: {name: m, poses: {list: [[0, 0, 60, 0], "
                                      "[10, 0, 60, 0]]}}\n";
  const auto r = ypsrig_sh(std::string(YPSRIG_EXE) + " run " + (dir_ / "two.yaml").string() +
                           " --rig " + kSourceDir + "/fixtures/rigs/sim.yaml --out " +
                           (dir_ / "out").string() + " 2>" + (dir_ / "stderr").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string err = slurp((dir_ / "stderr").string());
  EXPECT_NE(r.output.find("two on "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("record:  "), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("[1]"), std::string::npos) << "no progress on stdout: " << r.output;
  // "[2] main m (measure, attempt 1): PASS  station 1.2 s, wall 5.0 ms"
  const std::regex step(
      R"(\[2\] main m \(measure, attempt 1\): PASS  station [0-9.]+ (ms|s), wall [0-9.]+ (ms|s))");
  EXPECT_TRUE(std::regex_search(err, step)) << err;
  EXPECT_TRUE(std::regex_search(
      err, std::regex(R"(m: pose 2 of 2, [0-9.]+ (ms|s) elapsed \(station time [0-9.]+ (ms|s)\))")))
      << err;
  EXPECT_EQ((r.output + err).find('\033'), std::string::npos) << "no colour off a terminal";
}

// The record carries both clocks of every step: station time (the run's
// clock: simulated here, seconds per move) and wall time (milliseconds here),
// the figures every output shows.
TEST_F(RunCli, EveryStepOfTheRecordCarriesStationAndWallTime) {
  std::ofstream(dir_ / "two.yaml") << "procedure: two\nversion: 1\nsetup:\n  - home: all\n"
                                      "main:\n  - measure: {name: m, poses: {list: [[0, 0, 60, 0], "
                                      "[150, 0, 60, 0]]}}\n";
  const auto r = ypsrig("run " + (dir_ / "two.yaml").string() + " --rig " + kSourceDir +
                        "/fixtures/rigs/sim.yaml --batch --out " + (dir_ / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  auto j = ypsrig::rig::journal::Journal::open((dir_ / "out" / "journal.db").string());
  ASSERT_TRUE(j);
  const auto rec = ypsrig::rig::load_record(*j, 1);
  ASSERT_TRUE(rec) << rec.error().describe();
  ASSERT_EQ(rec->phases.size(), 2u);
  for (const auto& p : rec->phases) {
    SCOPED_TRACE(p.name);
    EXPECT_GE(p.start_time_millis, rec->start_time_millis);
    EXPECT_LE(p.start_time_millis, p.end_time_millis);
    EXPECT_LE(p.end_time_millis, rec->end_time_millis);
    EXPECT_LT(p.start_ns, p.end_ns);
  }
  const auto& m = rec->phases[1];
  EXPECT_GT(double(m.end_ns - m.start_ns) / 1e6, double(m.end_time_millis - m.start_time_millis))
      << "a 150 mm move takes longer in station time than the simulation takes in wall time";
}

TEST_F(RunCli, EveryHelpStatesTheExitCodes) {
  for (const char* cmd :
       {"--help", "run --help", "report --help", "validate --help", "sim serve --help"}) {
    const auto r = ypsrig(cmd);
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.output.find("Exit codes: 0 pass"), std::string::npos) << cmd << "\n" << r.output;
  }
  const auto sim = ypsrig("sim serve --help");
  EXPECT_NE(sim.output.find("holding 9000, 9001  late replies"), std::string::npos) << sim.output;
  EXPECT_EQ(sim.output.find(".hpp"), std::string::npos) << "said in words: " << sim.output;
}

// `ypsrig run` and `ypsrig report` share the default journal (runs/ in the
// current folder, where scripts/demo writes too), and `report last` is its
// newest run.
TEST_F(RunCli, ReportLastReadsTheDefaultJournalOfRun) {
  write_one_pose_procedure();
  const std::string in_dir = "cd " + dir_.string() + " && " + YPSRIG_EXE;
  const std::string run =
      in_dir + " run one.yaml --rig " + kSourceDir + "/fixtures/rigs/sim.yaml --batch";
  ASSERT_EQ(ypsrig_sh(run).code, 0);
  ASSERT_EQ(ypsrig_sh(run).code, 0);
  const auto last = ypsrig::testing::run_shell(in_dir + " report last");
  ASSERT_EQ(last.code, 0) << last.output;
  const auto second = ypsrig::testing::run_shell(in_dir + " report 2");
  ASSERT_EQ(second.code, 0) << second.output;
  EXPECT_EQ(last.output, second.output);
  const auto first = ypsrig::testing::run_shell(in_dir + " report 1");
  EXPECT_NE(last.output, first.output);
}

TEST_F(RunCli, StopSignalTerminatesWithTeardownAndKeepsEveryPose) {
  // SIGTERM once the run is under way (SIGINT would do the same, but a shell
  // without job control starts background jobs with SIGINT ignored).
  // A long measure step (the sim rig measures a pose in ~2 ms: acceptance.yaml
  // would end before the signal), so the signal lands in main, never in the
  // teardown whose outcome is checked.
  const auto proc = dir_ / "long.yaml";
  std::ofstream(proc) << "procedure: long\nversion: 1\nsetup:\n  - home: all\nmain:\n"
                         "  - measure: {name: m, poses: {random: {count: 20000, seed: 3, inside: "
                         "field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], yaw_deg: "
                         "[-170, 170]}}, limits: {point_error_mm: {stat: p95, max: 1000}}}\n"
                         "teardown:\n  - name: lights-off\n    leds: off\n  - name: park\n"
                         "    home: all\n";
  const std::string db = (dir_ / "out" / "journal.db").string();
  const auto r =
      ypsrig_sh("( " + std::string(YPSRIG_EXE) + " run " + proc.string() + " --rig " +
                calibrated_rig() + " --serial YPS-000004 --batch --out " + (dir_ / "out").string() +
                " & p=$!; "
                // Until a few poses are in the WAL (bounded: 200 x 50 ms).
                "for i in $(seq 200); do [ $(stat -c %s " +
                db +
                "-wal 2>/dev/null || "
                "echo 0) -gt 200000 ] && break; sleep 0.05; done; "
                "kill -TERM $p; wait $p )");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("outcome=ABORTED"), std::string::npos) << r.output;
  auto j = ypsrig::rig::journal::Journal::open(db);
  ASSERT_TRUE(j);
  const auto steps = j->steps(1);
  ASSERT_TRUE(steps);
  ASSERT_FALSE(steps->empty());
  EXPECT_EQ(steps->back().step, "park") << "teardown ran";
  EXPECT_EQ(steps->back().outcome, ypsrig::rig::journal::Outcome::kPass)
      << steps->back().message << "\n"
      << r.output;
  EXPECT_GT(*j->pose_count(1), 0) << "what was measured before the stop is kept";
}

}  // namespace

namespace {

// `ypsrig args` on a pseudo-terminal (stdin, stdout and stderr), typing
// `lines` one at a time, each after the terminal shows `after` (or at once
// when empty). Returns the exit code and everything shown; `no_color` sets
// NO_COLOR=1. Bounded: kTerminalTimeout.
constexpr auto kTerminalTimeout = std::chrono::seconds(60);

struct Typed {
  std::string after, line;
};

Run on_a_terminal(const std::string& args, const std::vector<Typed>& typed, bool no_color) {
  Run r;
  int master = -1;
  const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
  if (pid < 0) return r;
  if (pid == 0) {
    if (no_color)
      ::setenv("NO_COLOR", "1", 1);
    else
      ::unsetenv("NO_COLOR");
    ::execl("/bin/sh", "sh", "-c", (std::string(YPSRIG_EXE) + " " + args).c_str(), nullptr);
    ::_exit(127);
  }
  const auto end = std::chrono::steady_clock::now() + kTerminalTimeout;
  std::size_t next = 0, seen_at = 0;
  for (;;) {
    if (next < typed.size() && r.output.find(typed[next].after, seen_at) != std::string::npos) {
      seen_at = r.output.find(typed[next].after, seen_at) + typed[next].after.size();
      const std::string l = typed[next++].line + "\n";
      if (::write(master, l.data(), l.size()) != static_cast<ssize_t>(l.size())) break;
    }
    pollfd p{master, POLLIN, 0};
    if (::poll(&p, 1, 100) > 0) {
      char buf[4096];
      const ssize_t n = ::read(master, buf, sizeof buf);
      if (n <= 0) break;  // EIO: the child closed the terminal
      r.output.append(buf, static_cast<std::size_t>(n));
    }
    if (std::chrono::steady_clock::now() > end) {
      ::kill(pid, SIGKILL);
      break;
    }
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  ::close(master);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// A serial mistyped at the prompt is asked again on a terminal, and the one
// that matches is the record's DUT id; colour on a terminal unless NO_COLOR.
TEST_F(RunCli, OnATerminalAMistypedSerialIsAskedAgainAndColourFollowsNoColor) {
  std::ofstream(dir_ / "ask.yaml")
      << "procedure: ask\nversion: 1\nsetup:\n"
         "  - prompt: {text: \"Scan the serial\", pattern: \"^YPS-[0-9]{6}$\", into: serial}\n"
         "  - home: all\nmain:\n  - measure: {poses: {list: [[0, 0, 60, 0]]}}\n";
  const std::string args = "run " + (dir_ / "ask.yaml").string() + " --rig " + kSourceDir +
                           "/fixtures/rigs/sim.yaml --out " + (dir_ / "out").string();
  const auto r = on_a_terminal(args, {{"Scan the serial: ", "YPS-12"}, {"again", "YPS-000123"}},
                               /*no_color=*/false);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("'YPS-12' does not match ^YPS-[0-9]{6}$; again"), std::string::npos)
      << r.output;
  const auto rec = nlohmann::json::parse(slurp((dir_ / "out" / "run-1.json").string()));
  EXPECT_EQ(rec["dut_id"], "YPS-000123");
  EXPECT_NE(r.output.find("\033[32mPASS"), std::string::npos) << "PASS in green: " << r.output;

  const auto plain = on_a_terminal(args, {{"Scan the serial: ", "YPS-000124"}}, true);
  ASSERT_EQ(plain.code, 0) << plain.output;
  EXPECT_FALSE(std::regex_search(plain.output, std::regex("\033\\[[0-9;]*m")))
      << "NO_COLOR: no colour (SGR) sequence: " << plain.output;
}

// Not on a terminal (a script feeding stdin) a wrong answer is not asked
// again: exit 2, nothing created.
TEST_F(RunCli, OffATerminalAMistypedSerialIsBadInput) {
  const auto r =
      ypsrig_sh("echo YPS-12 | " + std::string(YPSRIG_EXE) + " run " + kAcceptance + " --rig " +
                kSourceDir + "/fixtures/rigs/sim.yaml --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("does not match ^YPS-[0-9]{6}$"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

}  // namespace

// Fleet results against a real PostgreSQL server (one throwaway cluster for
// this binary, pg_cluster.hpp; one database per test): two stations, the
// idempotence of push (twice, crash after COMMIT, server killed, connection
// dropped mid-transaction), least privilege, schema migration, and query and
// SPC on known data through the `ypsrig results` command line.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <random>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "fleet/pg_cluster.hpp"
#include "fleet/synthetic_runs.hpp"
#include "fleet/tcp_proxy.hpp"
#include "support/run_command.hpp"
#include "ypsrig/results/push.hpp"
#include "ypsrig/results/query.hpp"
#include "ypsrig/results/schema.hpp"
#include "ypsrig/results/spc.hpp"
#include "ypsrig/station/forwarder.hpp"

namespace ypsrig::testing {
namespace {

namespace fs = std::filesystem;
namespace jr = rig::journal;
using results::ServerUrl;

PgCluster* g_cluster = nullptr;

class ClusterEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    if (!PgCluster::available()) return;
    cluster_ = std::make_unique<PgCluster>();
    // The roles of rig/results/SCHEMA.md: an owner that migrates, a group
    // for stations (SELECT, INSERT) and one for readers (SELECT).
    cluster_->admin(
        "CREATE ROLE ypsrig_owner LOGIN; CREATE ROLE ypsrig_station NOLOGIN; "
        "CREATE ROLE ypsrig_reader NOLOGIN; CREATE ROLE station1 LOGIN IN ROLE ypsrig_station; "
        "CREATE ROLE station2 LOGIN IN ROLE ypsrig_station; "
        "CREATE ROLE quality LOGIN IN ROLE ypsrig_reader;");
    g_cluster = cluster_.get();
  }
  void TearDown() override {
    g_cluster = nullptr;
    cluster_.reset();
  }

 private:
  std::unique_ptr<PgCluster> cluster_;
};

class Fleet : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!g_cluster) GTEST_SKIP() << "PostgreSQL server binaries not found";
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    db_ = "t_" + name;
    g_cluster->admin("DROP DATABASE IF EXISTS " + db_);
    g_cluster->admin("CREATE DATABASE " + db_ + " OWNER ypsrig_owner");
    dir_ = fs::temp_directory_path() / ("ypsrig-fleet-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The owner's first push (empty journal) creates the schema.
    auto empty = open_journal("owner");
    const auto s = results::push(empty, url("ypsrig_owner"));
    ASSERT_TRUE(s.complete()) << s.stopped->message;
    ASSERT_EQ(s.schema_version, results::kServerSchemaVersion);
  }
  void TearDown() override { fs::remove_all(dir_); }

  ServerUrl url(const std::string& user, int port = 0) const {
    return *results::parse_server_url(g_cluster->url(user, db_, port));
  }
  std::string journal_path(const std::string& station) const {
    return (dir_ / (station + ".db")).string();
  }
  jr::Journal open_journal(const std::string& station) const {
    auto j = jr::Journal::open(journal_path(station), jr::Durability::kProcessCrash);
    if (!j) throw std::runtime_error(j.error().describe());
    return std::move(*j);
  }
  // One number from the server (as the superuser, to see everything).
  long count(const std::string& sql) const {
    auto c = results::Connection::open(url("postgres"));
    if (!c) throw std::runtime_error(c.error().message);
    auto r = c->exec(sql);
    if (!r) throw std::runtime_error(r.error().message);
    return std::stol(*r->rows.at(0).at(0));
  }
  // Runs of `station` with kMeasurements measurements and kPoses poses each.
  static constexpr int kMeasurements = 3, kPoses = 4;
  std::vector<std::string> add_runs(jr::Journal& j, const std::string& station, int n,
                                    const std::string& serial_prefix = "YPS-") {
    std::vector<std::string> uuids;
    for (int k = 0; k < n; ++k) {
      SyntheticRun r{serial_prefix + std::to_string(100000 + k),
                     station,
                     fmt::format("2026-12-{:02}T08:{:02}:00.000Z", 1 + k % 28, k % 60),
                     {{"point_error_mm", 0.1 * k}, {"position_error_mm", 0.2}, {"repeat_mm", 0.01}},
                     kPoses};
      uuids.push_back(j.run(journal_run(j, r))->uuid);
    }
    return uuids;
  }
  // The server holds exactly these runs once each, with all their rows.
  void expect_exactly_once(int runs) const {
    EXPECT_EQ(count("SELECT count(*) FROM ypsrig.runs"), runs);
    EXPECT_EQ(count("SELECT count(*) FROM ypsrig.measurements"), runs * kMeasurements);
    EXPECT_EQ(count("SELECT count(*) FROM ypsrig.poses"), runs * kPoses);
    EXPECT_EQ(count("SELECT count(*) FROM ypsrig.steps"), runs);
  }

  std::string db_;
  fs::path dir_;
};

TEST_F(Fleet, TwoStationsPushTheSameSerial) {
  auto a = open_journal("line3-st1");
  auto b = open_journal("line3-st2");
  add_runs(a, "line3-st1", 3);
  add_runs(b, "line3-st2", 2);  // the same serials YPS-100000, YPS-100001 again
  const auto sa = results::push(a, url("station1"));
  const auto sb = results::push(b, url("station2"));
  ASSERT_TRUE(sa.complete()) << sa.stopped->message;
  ASSERT_TRUE(sb.complete()) << sb.stopped->message;
  EXPECT_EQ(sa.inserted, 3);
  EXPECT_EQ(sb.inserted, 2);
  expect_exactly_once(5);

  // `ypsrig results query --serial` as the read-only role: both stations.
  const auto r = run_ypsrig("results query --from " + g_cluster->url("quality", db_) +
                            " --serial YPS-100001 --format json --measurements");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto runs = nlohmann::json::parse(r.output);
  ASSERT_EQ(runs.size(), 2u);
  std::set<std::string> stations;
  for (const auto& run : runs) {
    stations.insert(run["station"].get<std::string>());
    EXPECT_EQ(run["serial"], "YPS-100001");
    EXPECT_EQ(run["procedure"], "yps-acceptance");
    EXPECT_EQ(run["outcome"], "PASS");
    EXPECT_EQ(run["started_utc"], "2026-12-02T08:01:00.000Z");
    EXPECT_EQ(run["measurements"].size(), static_cast<std::size_t>(kMeasurements));
  }
  EXPECT_EQ(stations, (std::set<std::string>{"line3-st1", "line3-st2"}));
  EXPECT_NE(runs[0]["run_uuid"], runs[1]["run_uuid"]);
}

TEST_F(Fleet, TheStationRoleMayInsertAndReadButNotChangeOrDelete) {
  auto j = open_journal("st1");
  add_runs(j, "st1", 1);
  ASSERT_TRUE(results::push(j, url("station1")).complete()) << "INSERT and SELECT suffice";
  auto c = results::Connection::open(url("station1"));
  ASSERT_TRUE(c);
  for (const char* sql :
       {"UPDATE ypsrig.runs SET outcome='PASS'", "DELETE FROM ypsrig.poses", "TRUNCATE ypsrig.runs",
        "DROP TABLE ypsrig.steps", "CREATE TABLE ypsrig.x (a int)"}) {
    auto r = c->exec(sql);
    ASSERT_FALSE(r) << sql;
    EXPECT_NE(r.error().message.find("SQLSTATE 42501"), std::string::npos) << r.error().message;
  }
  auto reader = results::Connection::open(url("quality"));
  ASSERT_TRUE(reader);
  EXPECT_TRUE(reader->exec("SELECT count(*) FROM ypsrig.runs"));
  EXPECT_FALSE(reader->exec("INSERT INTO ypsrig.steps SELECT * FROM ypsrig.steps"))
      << "the reader role only reads";
}

TEST_F(Fleet, PushTwiceLeavesOneCopy) {
  auto j = open_journal("st1");
  add_runs(j, "st1", 4);
  const auto first = results::push(j, url("station1"));
  ASSERT_TRUE(first.complete());
  EXPECT_EQ(first.inserted, 4);
  const auto second = results::push(j, url("station1"));
  ASSERT_TRUE(second.complete());
  EXPECT_EQ(second.pending, 0) << "the outbox has them all";
  // Without the outbox (a journal restored from a backup): the server still
  // keeps one copy, keyed by the run's UUID.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(journal_path("st1").c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "DELETE FROM outbox", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(h);
  const auto third = results::push(j, url("station1"));
  ASSERT_TRUE(third.complete());
  EXPECT_EQ(third.pending, 4);
  EXPECT_EQ(third.already_there, 4);
  EXPECT_EQ(third.inserted, 0);
  expect_exactly_once(4);
}

TEST_F(Fleet, ACrashBetweenCommitAndOutboxLeavesOneCopy) {
  auto j = open_journal("st1");
  const auto uuids = add_runs(j, "st1", 5);
  results::PushOptions o;
  o.after_commit = [&](const std::string& uuid) -> Result<void> {
    if (uuid == uuids[2]) return fail(ErrorCode::kAborted, "the station died here");
    return {};
  };
  const auto crashed = results::push(j, url("station1"), o);
  ASSERT_FALSE(crashed.complete());
  EXPECT_EQ(crashed.inserted, 3) << "runs 0..2 committed";
  EXPECT_EQ(j.not_acknowledged(url("station1").outbox_key())->size(), 3u) << "2, 3, 4 pending";
  const auto again = results::push(j, url("station1"));
  ASSERT_TRUE(again.complete()) << again.stopped->message;
  EXPECT_EQ(again.already_there, 1);
  EXPECT_EQ(again.inserted, 2);
  expect_exactly_once(5);
}

TEST_F(Fleet, ServerKilledMidPushThenRestartedCompletesWithoutDuplicates) {
  auto j = open_journal("st1");
  const auto uuids = add_runs(j, "st1", 6);
  results::PushOptions o;
  o.attempts = 2;
  o.backoff = std::chrono::milliseconds(50);
  bool killed = false;
  o.before_commit = [&](const std::string& uuid) -> Result<void> {
    if (uuid == uuids[3] && !killed) {
      killed = true;
      g_cluster->stop(/*immediate=*/true);  // run 3's transaction is open
    }
    return {};
  };
  const auto s = results::push(j, url("station1"), o);
  ASSERT_TRUE(killed);
  ASSERT_FALSE(s.complete());
  EXPECT_EQ(s.stopped->code, ErrorCode::kDisconnected) << s.stopped->message;
  EXPECT_EQ(s.inserted, 3);
  g_cluster->start();
  const auto again = results::push(j, url("station1"));
  ASSERT_TRUE(again.complete()) << again.stopped->message;
  EXPECT_EQ(again.inserted, 3) << "run 3 was rolled back by the crash: sent again";
  EXPECT_EQ(again.already_there, 0);
  expect_exactly_once(6);
}

TEST_F(Fleet, AConnectionDroppedMidTransactionIsRetried) {
  TcpProxy proxy(g_cluster->port());
  auto j = open_journal("st1");
  const auto uuids = add_runs(j, "st1", 5);
  results::PushOptions o;
  o.backoff = std::chrono::milliseconds(20);
  int drops = 0;
  o.before_commit = [&](const std::string& uuid) -> Result<void> {
    if (uuid == uuids[2] && drops++ == 0) proxy.drop();  // inside run 2's transaction
    return {};
  };
  const auto s = results::push(j, url("station1", proxy.port()), o);
  ASSERT_TRUE(s.complete()) << s.stopped->message;
  EXPECT_EQ(drops, 2) << "run 2 was sent twice";
  EXPECT_GE(s.retries, 1);
  EXPECT_EQ(s.inserted, 5);
  expect_exactly_once(5);
}

TEST_F(Fleet, TheSchemaIsMigratedFromThePreviousVersionKeepingItsRuns) {
  // A database at version 1 with one run in version 1's shape.
  std::string old_db = db_ + "_v1";
  g_cluster->admin("DROP DATABASE IF EXISTS " + old_db);
  g_cluster->admin("CREATE DATABASE " + old_db + " OWNER ypsrig_owner");
  std::swap(db_, old_db);  // this test's database from here on
  {
    auto c = results::Connection::open(url("ypsrig_owner"));
    ASSERT_TRUE(c);
    ASSERT_EQ(*results::migrate(*c, 1), 1);
    ASSERT_TRUE(c->exec(
        "INSERT INTO ypsrig.runs VALUES ('00000000-0000-4000-8000-000000000001', 'YPS-000444', "
        "'old-st', 'yps-acceptance', '2', 'op', '0.1', 'PASS', '', '2026-11-01T08:00:00Z', NULL, "
        "'', '', '', '', now())"));
    ASSERT_TRUE(c->exec(
        "INSERT INTO ypsrig.measurements VALUES ('00000000-0000-4000-8000-000000000001', 'acc', "
        "1, 'point_error_mm', 0.5, 'mm', 0, 3, NULL, 0, 0, 'max', 'PASS', false, 'old-st', "
        "'2026-11-01T08:00:00Z')"));
  }
  auto j = open_journal("st1");
  add_runs(j, "st1", 1, "YPS-000");  // YPS-000100000
  const auto refused = results::push(j, url("station1"));
  ASSERT_FALSE(refused.complete()) << "a station role may not migrate";
  EXPECT_NE(refused.stopped->message.find("push once as the schema's owner"), std::string::npos)
      << refused.stopped->message;
  const auto s = results::push(j, url("ypsrig_owner"));
  ASSERT_TRUE(s.complete()) << s.stopped->message;
  EXPECT_EQ(s.schema_version, results::kServerSchemaVersion);
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.schema_migrations"), results::kServerSchemaVersion);
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.runs"), 2) << "the old run is kept";
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.poses"), kPoses);
  auto c = results::Connection::open(url("quality"));
  ASSERT_TRUE(c);
  auto runs = results::query_runs(*c, {"YPS-000444", "", "", std::nullopt, true, 10});
  ASSERT_TRUE(runs) << runs.error().message;
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ((*runs)[0].measurements.at(0).value, 0.5);
}

TEST_F(Fleet, ConformityFieldsArePushedAndQueriedAsTheRecordHasThem) {
  auto j = open_journal("st1");
  SyntheticRun r{"YPS-000777",
                 "st1",
                 "2026-12-03T08:00:00.000Z",
                 {{"point_error_mm", 1.0, 3.0, 0.4}, {"repeat_mm", 0.01, 3.0, std::nullopt}},
                 kPoses};
  journal_run(j, r);
  const auto s = results::push(j, url("station1"));
  ASSERT_TRUE(s.complete()) << s.stopped->message;
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.measurements WHERE u_expanded = 0.4 AND "
                  "decision = 'accept' AND conformity->'decision'->>'rule' = 'guarded'"),
            1);
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.measurements WHERE u_expanded IS NULL AND "
                  "conformity->'uncertainty' = 'null'::jsonb"),
            1)
      << "a measurement without uncertainty stores null, not zero";
  // Pose k carries 0.05 (k + 1) mm: all kPoses of them arrive.
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.poses WHERE abs(position_u_mm - 0.05 * (idx + 1)) "
                  "< 1e-12"),
            kPoses);

  auto c = results::Connection::open(url("quality"));
  ASSERT_TRUE(c);
  auto runs = results::query_runs(*c, {"YPS-000777", "", "", std::nullopt, true, 10});
  ASSERT_TRUE(runs) << runs.error().message;
  const auto json = nlohmann::json::parse(results::runs_json(*runs, true));
  ASSERT_EQ(json.size(), 1u);
  const auto& ms = json[0]["measurements"];
  ASSERT_EQ(ms.size(), 2u);
  const auto& point = ms[0]["name"] == "point_error_mm" ? ms[0] : ms[1];
  EXPECT_EQ(point["uncertainty"]["expanded"], 0.4);
  EXPECT_EQ(point["uncertainty"]["coverage_factor"], 2);
  EXPECT_EQ(point["uncertainty"]["budget"][0]["source"], "image_noise");
  EXPECT_EQ(point["decision"]["rule"], "guarded");
  EXPECT_EQ(point["decision"]["acceptance_limits"]["max"], 2.6);
  EXPECT_EQ(point["decision"]["outcome"], "accept");
  const std::string csv = results::runs_csv(*runs, true);
  EXPECT_NE(csv.find(",expanded_uncertainty,decision\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",0.4,accept\n"), std::string::npos) << csv;
}

TEST_F(Fleet, QueryAndSpcOnKnownData) {
  // 30 runs of one measurand on st1, a day apart: 20 in control, then a
  // drift of +0.4 mm; and 5 on st2 that the station filter leaves out.
  std::mt19937 rng(2026);  // seeded
  std::normal_distribution<double> noise(1.0, 0.05);
  std::vector<double> values;
  auto st1 = open_journal("st1");
  auto st2 = open_journal("st2");
  for (int k = 0; k < 30; ++k) {
    values.push_back(noise(rng) + (k >= 20 ? 0.4 : 0.0));
    journal_run(st1, {fmt::format("YPS-{:06}", k),
                      "st1",
                      fmt::format("2026-11-{:02}T10:00:00.000Z", 1 + k),
                      {{"position_error_mm", values.back(), 1.3}},
                      1});
  }
  for (int k = 0; k < 5; ++k)
    journal_run(st2, {fmt::format("YPS-9{:05}", k),
                      "st2",
                      fmt::format("2026-11-{:02}T11:00:00.000Z", 1 + k),
                      {{"position_error_mm", 9.0, 1.3}},
                      1});
  ASSERT_TRUE(results::push(st1, url("station1")).complete());
  ASSERT_TRUE(results::push(st2, url("station2")).complete());

  // Expected values, computed here from the values pushed.
  double sum = 0, ss = 0, mr = 0;
  int passed = 0;
  for (double v : values) sum += v, passed += v <= 1.3 ? 1 : 0;
  const double mean = sum / 30;
  for (std::size_t i = 0; i < values.size(); ++i) {
    ss += (values[i] - mean) * (values[i] - mean);
    if (i) mr += std::fabs(values[i] - values[i - 1]);
  }
  const double sigma = std::sqrt(ss / 29), sigma_w = mr / 29 / 1.128;
  const double cpk = std::min(1.3 - mean, mean - 0.0) / (3 * sigma_w);
  constexpr double kPrinted = 1e-9;  // JSON carries doubles in full; a margin for the sums' order

  const auto r = run_ypsrig("results spc --from " + g_cluster->url("quality", db_) +
                            " --measurement position_error_mm --station st1 --format json");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["samples"], 30);
  EXPECT_NEAR(j["mean"].get<double>(), mean, kPrinted);
  EXPECT_NEAR(j["sigma_overall"].get<double>(), sigma, kPrinted);
  EXPECT_NEAR(j["sigma_within"].get<double>(), sigma_w, kPrinted);
  EXPECT_NEAR(j["cpk"].get<double>(), cpk, kPrinted);
  EXPECT_NEAR(j["cp"].get<double>(), 1.3 / (6 * sigma_w), kPrinted);
  EXPECT_NEAR(j["yield"].get<double>(), passed / 30.0, kPrinted);
  // Limits from all values: the drift moves the centre, the in-control
  // part below it is flagged too. With the in-control period as baseline
  // the drift (8 sigma of the noise) puts every drifted sample beyond 3
  // sigma (rule 1), and no sample before it. (Rules 2-4 may raise a false
  // alarm in control: their in-control run length is finite.)
  bool early = false;
  for (const auto& v : j["violations"]) early = early || v["sample"].get<int>() < 20;
  EXPECT_TRUE(early) << r.output;
  const auto b = run_ypsrig("results spc --from " + g_cluster->url("quality", db_) +
                            " --measurement position_error_mm --station st1 --baseline 20");
  ASSERT_EQ(b.code, 0) << b.output;
  const auto jb = nlohmann::json::parse(b.output);
  std::set<int> beyond_3_sigma;
  for (const auto& v : jb["violations"])
    if (v["rule"] == 1) beyond_3_sigma.insert(v["sample"].get<int>());
  std::set<int> drifted;
  for (int k = 20; k < 30; ++k) drifted.insert(k);
  EXPECT_EQ(beyond_3_sigma, drifted) << b.output;
  EXPECT_EQ(jb["baseline"], 20);

  const auto all = run_ypsrig("results spc --from " + g_cluster->url("quality", db_) +
                              " --measurement position_error_mm --format json");
  EXPECT_EQ(nlohmann::json::parse(all.output)["samples"], 35) << "both stations";
  const auto since =
      run_ypsrig("results spc --from " + g_cluster->url("quality", db_) +
                 " --measurement position_error_mm --station st1 --since 2026-11-21");
  EXPECT_EQ(nlohmann::json::parse(since.output)["samples"], 10);
  const auto html = run_ypsrig("results spc --from " + g_cluster->url("quality", db_) +
                               " --measurement position_error_mm --format html");
  ASSERT_EQ(html.code, 0);
  EXPECT_NE(html.output.find("<svg"), std::string::npos);

  // query: newest first, filters, CSV and table forms.
  const auto q = run_ypsrig("results query --from " + g_cluster->url("quality", db_) +
                            " --station st1 --since 2026-11-28 --format json");
  ASSERT_EQ(q.code, 0) << q.output;
  const auto runs = nlohmann::json::parse(q.output);
  ASSERT_EQ(runs.size(), 3u);
  EXPECT_EQ(runs[0]["started_utc"], "2026-11-30T10:00:00.000Z");
  EXPECT_EQ(runs[2]["started_utc"], "2026-11-28T10:00:00.000Z");
  const auto csv = run_ypsrig("results query --from " + g_cluster->url("quality", db_) +
                              " --serial YPS-000029 --format csv");
  EXPECT_EQ(csv.output.rfind("run_uuid,serial,station,procedure", 0), 0u) << csv.output;
  const std::string outcome = values[29] <= 1.3 ? "PASS" : "FAIL";
  EXPECT_NE(csv.output.find(",YPS-000029,st1,yps-acceptance,3,op," + outcome + ","),
            std::string::npos)
      << csv.output;
  const auto none = run_ypsrig("results query --from " + g_cluster->url("quality", db_) +
                               " --procedure nothing-like-this --format table");
  EXPECT_NE(none.output.find("0 runs"), std::string::npos) << none.output;
}

TEST_F(Fleet, PushFromTheCommandLineIsIdempotent) {
  auto j = open_journal("st1");
  add_runs(j, "st1", 2);
  const std::string cmd =
      "results push --db " + journal_path("st1") + " --to " + g_cluster->url("station1", db_);
  const auto first = run_ypsrig(cmd);
  ASSERT_EQ(first.code, 0) << first.output;
  EXPECT_NE(first.output.find("2 of 2 run(s) pushed"), std::string::npos) << first.output;
  const auto second = run_ypsrig(cmd);
  ASSERT_EQ(second.code, 0) << second.output;
  EXPECT_NE(second.output.find("0 of 0 run(s) pushed"), std::string::npos) << second.output;
  expect_exactly_once(2);
}

TEST_F(Fleet, RunWithPushForwardsAndAnAbsentServerNeverChangesTheOutcome) {
  const std::string run =
      std::string("run ") + YPSRIG_SOURCE_DIR + "/procedures/acceptance.yaml --rig " +
      YPSRIG_SOURCE_DIR +
      "/fixtures/rigs/sim.yaml --serial YPS-000444 --station st1 --batch --out " +
      (dir_ / "st1").string();
  const int absent = PgCluster::free_port();  // nobody listens there
  const auto away =
      run_ypsrig(run + " --push postgresql://station1@127.0.0.1:" + std::to_string(absent) + "/" +
                 db_ + "?connect_timeout=2");
  const auto plain = run_ypsrig(run);
  ASSERT_TRUE(plain.code == 0 || plain.code == 1) << plain.output;
  EXPECT_EQ(away.code, plain.code) << "the unit's outcome, whatever the server\n" << away.output;
  EXPECT_NE(away.output.find("kept in the outbox"), std::string::npos) << away.output;
  const auto third = run_ypsrig(run + " --push " + g_cluster->url("station1", db_));
  EXPECT_EQ(third.code, plain.code) << third.output;
  EXPECT_NE(third.output.find("3 of 3 run(s) pushed"), std::string::npos)
      << "the two runs kept in the outbox caught up\n"
      << third.output;
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.runs WHERE serial = 'YPS-000444'"), 3);
  EXPECT_GT(count("SELECT count(*) FROM ypsrig.poses"), 0);
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.runs WHERE traceability->'files'->'procedure'->>"
                  "'sha256' <> ''"),
            3)
      << "the procedure's hash travels with the run";
}

// The operator station's --push (rig/station/forwarder.hpp): pushes in the
// background; with the server away the runs stay in the outbox, and a later
// push (the next unit's) catches up, each run once.
TEST_F(Fleet, TheStationForwarderCatchesUpAfterTheServerWasAway) {
  auto j = open_journal("st1");
  add_runs(j, "st1", 2);
  // Until the forwarder has done what is expected of it (a push takes
  // milliseconds on loopback; an absent server answers at once).
  const auto wait_until = [](const std::function<bool()>& done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!done() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return done();
  };
  {
    const int absent = PgCluster::free_port();  // nobody listens there
    station::Forwarder away(journal_path("st1"), url("station1", absent));
    ASSERT_TRUE(wait_until([&] { return !away.status().last_error.empty(); }));
    EXPECT_EQ(away.status().pushed, 0);
  }
  EXPECT_EQ(count("SELECT count(*) FROM ypsrig.runs"), 0);
  add_runs(j, "st1", 1, "YPS-9");
  station::Forwarder back(journal_path("st1"), url("station1"));
  ASSERT_TRUE(wait_until([&] { return back.status().pushed == 3; })) << back.status().last_error;
  EXPECT_TRUE(back.status().last_error.empty());
  back.kick();  // again: nothing more to send
  ASSERT_TRUE(wait_until([&] { return back.status().pending == 0; }));
  expect_exactly_once(3);
}

TEST_F(Fleet, ABadPushUrlIsRefusedBeforeTheRun) {
  const auto r =
      run_ypsrig(std::string("run ") + YPSRIG_SOURCE_DIR + "/procedures/acceptance.yaml --rig " +
                 YPSRIG_SOURCE_DIR + "/fixtures/rigs/sim.yaml --serial YPS-1 --batch --out " +
                 (dir_ / "st1").string() + " --push 'postgresql://st:pw9secret@h:x/db'");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--push: bad server URL"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("pw9secret"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "st1" / "journal.db")) << "refused before anything ran";
}

}  // namespace
}  // namespace ypsrig::testing

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new ypsrig::testing::ClusterEnvironment);
  const int rc = RUN_ALL_TESTS();
  if (rc == 0 && !ypsrig::testing::PgCluster::available()) return YPSRIG_FLEET_SKIP_CODE;
  return rc;
}

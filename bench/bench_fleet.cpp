// Fleet results load bench (issue 17): S simulated stations push R runs each
// (M measurements, P poses per run) concurrently to a throwaway PostgreSQL
// cluster (tests/fleet/pg_cluster.hpp), then the latency of `query --serial`
// and of `spc` over one month of one measurand.
//
//   bench_fleet [--stations S] [--runs R] [--measurements M] [--poses P] [--queries Q]
//
// Defaults (4 x 100 runs, 25 measurements, 40 poses) finish in about a
// minute on a 2-core machine; the size is --stations 20 --runs 1000.
// Runs start one every 30 days / R apart, so each measurand has a month of
// samples per station. Prints: journal fill time, push throughput (runs/s),
// p50/p95 of query --serial and spc (library over an open connection, and the
// `ypsrig` command line end to end when YPSRIG_EXE is given).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "fleet/pg_cluster.hpp"
#include "fleet/synthetic_runs.hpp"
#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/record.hpp"
#include "ypsrig/results/push.hpp"
#include "ypsrig/results/query.hpp"
#include "ypsrig/results/schema.hpp"
#include "ypsrig/results/spc.hpp"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using namespace ypsrig;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  int stations = 4, runs = 100, measurements = 25, poses = 40, queries = 50;
  for (int i = 1; i + 1 < argc; i += 2) {
    const int v = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--stations"))
      stations = v;
    else if (!std::strcmp(argv[i], "--runs"))
      runs = v;
    else if (!std::strcmp(argv[i], "--measurements"))
      measurements = v;
    else if (!std::strcmp(argv[i], "--poses"))
      poses = v;
    else if (!std::strcmp(argv[i], "--queries"))
      queries = v;
    else {
      std::fprintf(stderr, "bench_fleet: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (!testing::PgCluster::available()) {
    std::fprintf(stderr, "bench_fleet: PostgreSQL server binaries not found\n");
    return 77;
  }
  testing::PgCluster cluster;
  cluster.admin(
      "CREATE ROLE ypsrig_owner LOGIN; CREATE ROLE ypsrig_station NOLOGIN; "
      "CREATE ROLE ypsrig_reader NOLOGIN; CREATE ROLE station LOGIN IN ROLE ypsrig_station; "
      "CREATE ROLE quality LOGIN IN ROLE ypsrig_reader");
  cluster.admin("CREATE DATABASE fleet OWNER ypsrig_owner");
  {
    auto c =
        results::Connection::open(*results::parse_server_url(cluster.url("ypsrig_owner", "fleet")));
    if (!c || !results::migrate(*c)) return 3;
  }
  const fs::path dir =
      fs::temp_directory_path() / ("ypsrig-bench-fleet-" + std::to_string(::getpid()));
  fs::create_directories(dir);

  // 1. Journals: station s, run k starts at base + k * (30 days / R).
  const std::int64_t base = *ypsrig::parse_iso_utc("2026-11-01T00:00:00Z");
  const std::int64_t step_ms = 30LL * 24 * 3600 * 1000 / std::max(1, runs);
  auto t0 = Clock::now();
  {
    std::vector<std::thread> fill;
    for (int s = 0; s < stations; ++s)
      fill.emplace_back([&, s] {
        auto j = rig::journal::Journal::open((dir / fmt::format("st{:02}.db", s)).string(),
                                             rig::journal::Durability::kProcessCrash);
        std::mt19937 rng(static_cast<unsigned>(1000 + s));  // seeded per station
        std::normal_distribution<double> noise(1.0, 0.1);
        for (int k = 0; k < runs; ++k) {
          testing::SyntheticRun r{fmt::format("YPS-{:02}{:05}", s, k),
                                  fmt::format("st{:02}", s),
                                  ypsrig::iso_utc(base + k * step_ms),
                                  {},
                                  poses};
          for (int m = 0; m < measurements; ++m)
            r.measurements.push_back({fmt::format("m{:02}", m), noise(rng), 1.5});
          testing::journal_run(*j, r);
        }
      });
    for (auto& t : fill) t.join();
  }
  const double fill_s = ms_since(t0) / 1000;

  // 2. Concurrent push, one thread (one connection) per station.
  t0 = Clock::now();
  std::vector<results::PushSummary> sums(static_cast<std::size_t>(stations));
  {
    std::vector<std::thread> push;
    for (int s = 0; s < stations; ++s)
      push.emplace_back([&, s] {
        auto j = rig::journal::Journal::open((dir / fmt::format("st{:02}.db", s)).string());
        sums[static_cast<std::size_t>(s)] =
            results::push(*j, *results::parse_server_url(cluster.url("station", "fleet")));
      });
    for (auto& t : push) t.join();
  }
  const double push_s = ms_since(t0) / 1000;
  int pushed = 0;
  for (const auto& s : sums) {
    if (!s.complete()) std::fprintf(stderr, "push stopped: %s\n", s.stopped->message.c_str());
    pushed += s.inserted;
  }
  cluster.admin("VACUUM ANALYZE", "fleet");

  // 3. Latencies, as the reader role.
  const std::string reader = cluster.url("quality", "fleet");
  auto c = results::Connection::open(*results::parse_server_url(reader));
  std::mt19937 rng(7);
  std::vector<double> q_lib, spc_lib, q_cli, spc_cli;
  std::size_t spc_n = 0;
  const std::int64_t month_ago = base;  // the whole month of samples
  for (int i = 0; i < queries; ++i) {
    const auto sn = fmt::format("YPS-{:02}{:05}", rng() % static_cast<unsigned>(stations),
                                rng() % static_cast<unsigned>(runs));
    auto t = Clock::now();
    auto r = results::query_runs(*c, {sn, "", "", std::nullopt, true, 1000});
    q_lib.push_back(ms_since(t));
    if (!r || r->size() != 1) std::fprintf(stderr, "query %s: unexpected answer\n", sn.c_str());
    const auto name = fmt::format("m{:02}", rng() % static_cast<unsigned>(measurements));
    t = Clock::now();
    auto smp = results::spc_samples(*c, {name, "", "", month_ago});
    const auto sum = results::spc_summary(*smp);
    const std::string json = results::spc_json({name, "", "", month_ago}, *smp, sum);
    spc_lib.push_back(ms_since(t));
    spc_n = smp->size();
  }
#ifdef YPSRIG_EXE
  const int cli_runs = std::min(queries, 20);
  for (int i = 0; i < cli_runs; ++i) {
    const auto sn = fmt::format("YPS-{:02}{:05}", rng() % static_cast<unsigned>(stations),
                                rng() % static_cast<unsigned>(runs));
    auto t = Clock::now();
    if (std::system((std::string(YPSRIG_EXE) + " results query --from " + reader + " --serial " +
                     sn + " --format json >/dev/null")
                        .c_str()) != 0)
      std::fprintf(stderr, "query CLI failed\n");
    q_cli.push_back(ms_since(t));
    t = Clock::now();
    if (std::system((std::string(YPSRIG_EXE) + " results spc --from " + reader +
                     " --measurement m00 --since 2026-11-01 >/dev/null")
                        .c_str()) != 0)
      std::fprintf(stderr, "spc CLI failed\n");
    spc_cli.push_back(ms_since(t));
  }
#endif
  fs::remove_all(dir);

  std::printf("bench_fleet: %d stations x %d runs (%d measurements, %d poses per run)\n", stations,
              runs, measurements, poses);
  std::printf("journals filled in %.1f s\n", fill_s);
  std::printf("push: %d runs in %.2f s = %.1f runs/s (%d concurrent stations)\n", pushed, push_s,
              pushed / push_s, stations);
  std::printf("query --serial (library, connected): p50 %.2f ms, p95 %.2f ms (%d queries)\n",
              percentile(q_lib, 0.5), percentile(q_lib, 0.95), queries);
  std::printf("spc, one measurand over a month, %zu samples (library): p50 %.1f ms, p95 %.1f ms\n",
              spc_n, percentile(spc_lib, 0.5), percentile(spc_lib, 0.95));
  if (!q_cli.empty()) {
    std::printf(
        "ypsrig results query --serial (process, connect included): p50 %.1f ms, p95 %.1f ms\n",
        percentile(q_cli, 0.5), percentile(q_cli, 0.95));
    std::printf("ypsrig results spc (process): p50 %.1f ms, p95 %.1f ms\n",
                percentile(spc_cli, 0.5), percentile(spc_cli, 0.95));
  }
  std::printf("targets: query p95 <= 50 ms, spc p95 <= 500 ms\n");
  return pushed == stations * runs ? 0 : 1;
}

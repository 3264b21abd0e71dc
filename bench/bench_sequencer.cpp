// Sequencer costs that do not depend on hardware: committing one pose to the
// journal (9 LEDs x 3 units, as on sim.yaml) under both durability settings,
// and expanding pose plans; and whole measure runs on the simulated rig
// (fixtures/rigs/sim.yaml, simulated clock at scale 0: nothing waits, so the
// time is the controller's plus the simulation's line rendering).
//
// BM_SimRun10000/<durability> is issue 7's target: a 10 000-pose measure run
// in <= 10 s with memory that does not grow with the number of poses. The
// Stage, LedBank and LinearCcdArray are wrapped in timing decorators (same
// interfaces), so the controller's overhead per pose is the run's time minus
// the time spent inside the simulated devices; the time inside the CCD's
// capture is the simulator's line rendering. RSS (peak and current) is read at
// pose 1 000 and at the end. It prints one summary line per durability.
//
// The target is the controller's: a zero-latency rig's run takes the
// controller's time alone, i.e. the run's time minus the time inside the
// simulated devices (whose line rendering is the simulation's physics).
// Measured 2026-12-16 on this 2-vCPU VM, unloaded, RelWithDebInfo:
//   normal: zero-latency 5.24 s (0.52 ms/pose controller overhead): met;
//           with the simulator's physics 29.3 s, 341 poses/s (2.31 ms/pose
//           rendering 8.2 captures of 3 lines)
//   full:   zero-latency 7.24 s (0.72 ms/pose: the fsync per pose): met;
//           with the physics 29.0 s
//   current RSS 14.3 MB at pose 1000, 15.5 MB at 5000, 14.7-15.6 MB at 10000:
//   flat once SQLite's page cache (2 MB) is full (37-80 B/pose, noise).
// Before the renderer's fast path: ~29 ms CPU per pose, 95 % rendering.
// Issue 19 (2026-12-17): the three units' lines render in parallel on a
// persistent pool (per-unit noise streams: the lines do not depend on the
// thread count), the pixel noise is splitmix64 + a 256-layer ziggurat, the
// line profile steps its Gaussian factors by products, the fixed pattern is
// one fused pass. Callgrind on one acceptance run (same poses and captures):
// rendering 806 M -> 477 M instructions (1.69x fewer), split 234 M / 243 M
// between the caller and the pool's worker; the whole run 1041 M -> 730 M.
// Wall time could not be measured unloaded: on 2026-12-17 the 2-vCPU VM ran
// at load 13-18 (seven other builds), and SimRun10000/normal took 83.9 s
// wall, 24.8 s CPU (controller 1.34 ms/pose, rendering 6.8 ms/pose, all
// inflated by the load). Projected on an idle machine from the 2026-12-16
// figures: rendering 18-23 s / 1.69 / 2 threads = 5.4-6.8 s + controller
// ~5 s = ~10.5-12 s. That projection was wrong; measured 2026-12-17 15:01 UTC
// on the same VM with nothing else running (load average 1.2, falling):
//   normal: 20.7 s wall, 19.8 s CPU, 482 poses/s: 1.44 ms/pose in the CCD
//           (rendering, 8.2 captures; was 2.31), 0.55 ms/pose controller
//           (zero-latency 5.54 s: met)
//   full:   24.0 s wall, 30.0 s CPU; zero-latency 8.31 s (met)
//   RSS 14.7 MB at pose 1000, 14.9 MB at 10000.
// The physics run's 10 s target is not met (2.1x off): rendering is still
// 70 % of the time and the pool's second thread gains little.
// Then (2026-12-17 17:00 UTC, idle): the ziggurat's sign bit applied without
// a branch (it was mispredicted half the time: one line 98.8 -> 80.8 us in
// bench_lines' RenderLineSimRig) and no Mersenne Twister seeded per line:
//   normal: 18.3 s wall, 24.7 s CPU, 546 poses/s: 1.12 ms/pose in the CCD,
//           0.61 ms/pose controller (zero-latency 6.1 s)
//   RSS 13.6 MB at pose 1000, 14.8 MB at 10000 (35 B/pose: flat).
// A line set: 256 us on one thread, 182 us on two (bench_sim's
// RenderLineSetThreads): the three units on two threads take two units' time.
// Then (issue 19, branch render, 2026-12-17 22:31-22:34 UTC, load average
// 2.2-3.3 from another build on the 2 vCPUs: wall figures inflated, compare
// the pairs): the static profile's Gaussian CDF and its antiderivative from a
// table of Taylor coefficients (no erfc/exp per point, 3e-14 of erf), the
// whole-line passes (fill, fixed pattern, saturation and clip checks) as
// SIMD maps, no lround in prepare_dark_line; the noise stream unchanged
// (rendered lines bit-identical on 3000 sim-like lines). Callgrind, one
// SimMeasureRun/50 (same poses, captures): rendering 581 M -> 373 M
// instructions (1.56x fewer; per line ~466 k -> ~299 k: expected electrons
// 242 k -> 98 k, noise 224 k -> 201 k), controller 185 M -> 172 M, whole
// process 820 M -> 599 M. SimRun10000/normal, the base (main's build of
// 16d5b57) and this branch run alternately, twice each:
//   base:   28.0-28.7 s wall, 23.4-24.2 s CPU, 1.93-1.94 ms/pose in the CCD,
//           controller 0.75-0.81 ms/pose (zero-latency 7.5-8.1 s)
//   branch: 23.8-24.2 s wall, 19.5-20.8 s CPU, 1.41-1.42 ms/pose in the CCD,
//           controller 0.84-0.88 ms/pose (zero-latency 8.4-8.8 s; the
//           controller's instructions fell 7 %: load noise)
//   RSS (peak) 15.3-15.5 MB at pose 1000, 16.4-16.6 MB at 10000 (35 B/pose)
//   in both.
// One line (bench_lines' RenderLineSimRig) 77.0 -> 37.5 us; a line set on
// one thread 180 -> 108 us, on two 196 -> 113 us wall (the second thread
// gains nothing under this load). Projected on the idle machine of the
// 17:00 figures: 1.12 / 1.56 = 0.72 ms/pose rendering + 0.57 ms controller
// = ~13 s: the 10 s target is still not met. What is left: the noise
// (splitmix64 + ziggurat, ~34 instructions of ~55 per element; wyrand saved
// 7 % of a line but another stream moves seeded statistical tests by their
// sampling error), the profile (~57 k instructions a line, 2 table Taylor
// sums per pixel edge per quadrature node), the controller (process_line
// ~1.7 M instructions a pose).
// Then (issue 19, 2026-12-18): the captures pipelined (LinearCcdArray::
// begin_capture: LED k+1 integrates and its lines render while LED k's are
// searched; the dark references prepared during LED 0's) and the next set's
// line noise drawn ahead by the idle render worker (solver::
// line_noise_normals; the lines bit-identical). Measured 01:11 UTC on the
// idle 2-vCPU VM (load 0.7 before the first run), RelWithDebInfo, five runs:
//   normal: 8.79-9.23 s wall (median 9.06 s), 13.8-14.4 s CPU: the 10 s
//           target is met (13.5 s on the same machine at 00:24 before);
//           0.37-0.39 ms/pose in the CCD (waiting for lines), 0.44-0.46
//           ms/pose controller (zero-latency 4.35-4.64 s)
//   full:   11.4 s wall (the fsync per pose; zero-latency 6.2 s)
//   RSS 15.8 MB at pose 1000, 16.9 MB at 10000 (35 B/pose: flat).
// Run (both durabilities, ~2 min):
//   build/bench/bench_sequencer --benchmark_filter=SimRun10000
// Everything: build/bench/bench_sequencer
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/rig_factory.hpp"

#include "ypsrig/rig/journal/journal.hpp"
#include "ypsrig/rig/procedure/loader.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"

namespace {

namespace fs = std::filesystem;
using namespace ypsrig::rig;

journal::PoseRecord pose(std::int64_t i) {
  journal::PoseRecord p;
  p.step = "static";
  p.index = i;
  p.commanded = {double(i), 0, 60, 0, 0, 0};
  p.actual = p.commanded;
  p.truth = {0, 0, 145, 1, 0, 0, 0};
  p.solved = p.truth;
  p.status = "ok";
  for (int led = 0; led < 9; ++led)
    for (int u = 0; u < 3; ++u) p.observations.push_back({led, u, 1824.0 + u, "ok"});
  return p;
}

void commit(benchmark::State& state, journal::Durability d) {
  const auto db =
      fs::temp_directory_path() / ("ypsrig-bench-" + std::to_string(::getpid()) + ".db");
  fs::remove(db);
  auto j = journal::Journal::open(db.string(), d);
  if (!j) {
    state.SkipWithError(j.error().describe().c_str());
    return;
  }
  const auto run = *j->begin_run({});
  std::int64_t i = 0;
  for (auto _ : state)
    if (!j->commit_pose(run, pose(i++))) state.SkipWithError("commit failed");
  state.SetItemsProcessed(state.iterations());
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
}

void BM_JournalCommitPose_PowerLoss(benchmark::State& s) {
  commit(s, journal::Durability::kPowerLoss);
}
void BM_JournalCommitPose_ProcessCrash(benchmark::State& s) {
  commit(s, journal::Durability::kProcessCrash);
}
BENCHMARK(BM_JournalCommitPose_PowerLoss)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_JournalCommitPose_ProcessCrash)->Unit(benchmark::kMicrosecond);

void BM_ExpandRandomPlan10000(benchmark::State& state) {
  const auto p = procedure::load_procedure_string(
      "procedure: b\nversion: 1\nmain:\n  - measure: {poses: {random: {count: 10000, seed: 1, "
      "x: [-100, 100], y: [-100, 100], z: [0, 100], yaw_deg: [-180, 180]}}}\n",
      "bench.yaml");
  const auto& plan = std::get<procedure::MeasureStep>(p.main[0].body).poses;
  for (auto _ : state)
    benchmark::DoNotOptimize(procedure::expand(plan, procedure::StageEnvelope::unlimited(), 3));
}
BENCHMARK(BM_ExpandRandomPlan10000)->Unit(benchmark::kMillisecond);

long max_rss_kb() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// One measure step of state.range(0) random poses on the simulated rig.
void BM_SimMeasureRun(benchmark::State& state) {
  const auto desc =
      load_rig_file((fs::path(YPSRIG_SOURCE_DIR) / "fixtures/rigs/sim.yaml").string());
  const auto n = state.range(0);
  const auto proc = procedure::load_procedure_string(
      "procedure: b\nversion: 1\nsetup:\n  - home: all\nmain:\n  - measure: {name: m, poses: "
      "{random: {count: " +
          std::to_string(n) +
          ", seed: 1, inside: field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], "
          "yaw_deg: [-170, 170]}}, limits: {point_error_mm: {stat: p95, max: 1000}}}\n",
      "bench.yaml");
  const auto db =
      fs::temp_directory_path() / ("ypsrig-bench-run-" + std::to_string(::getpid()) + ".db");
  const long rss0 = max_rss_kb();
  double seconds = 0;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove(db);
    auto devices = build_rig(desc);
    engine::RigModel model;
    model.sensor = desc.world->sensor_as_built;
    for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
    model.T_flange_body = desc.world->T_flange_body;
    model.T_world_base = desc.world->T_world_base;
    engine::HardwareExecutor exec({*devices.stage, *devices.leds, *devices.ccd, *devices.clock},
                                  model);
    auto j = journal::Journal::open(db.string(), journal::Durability::kProcessCrash);
    if (!j || !exec.bring_up()) {
      state.SkipWithError("cannot set up the sim rig");
      return;
    }
    const auto run = *j->begin_run({});
    engine::RunControl control;
    engine::Sequencer seq(proc, exec, *devices.clock, control, &*j, run);
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    const auto rep = seq.run();
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (rep.outcome != journal::Outcome::kPass) state.SkipWithError(rep.message.c_str());
  }
  state.counters["poses_per_s"] = double(n) * double(state.iterations()) / seconds;
  state.counters["ms_per_pose"] = 1e3 * seconds / (double(n) * double(state.iterations()));
  state.counters["peak_rss_growth_kB"] = double(max_rss_kb() - rss0);
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
}
BENCHMARK(BM_SimMeasureRun)->Arg(50)->Arg(400)->Iterations(1)->Unit(benchmark::kMillisecond);

// ---- the 10 000-pose run -------------------------------------------------

using Clock = std::chrono::steady_clock;

// Adds the wall time of each call to `acc`.
template <class F>
auto timed(double& acc, F&& f) {
  const auto t0 = Clock::now();
  auto r = f();
  acc += std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

class TimedStage final : public ypsrig::drivers::Stage {
 public:
  TimedStage(ypsrig::drivers::Stage& inner, double& seconds) : in_(inner), s_(seconds) {}
  std::string name() const override { return in_.name(); }
  ypsrig::Result<void> on_configure() override {
    return timed(s_, [&] { return in_.configure(); });
  }
  ypsrig::Result<void> on_activate() override {
    return timed(s_, [&] { return in_.activate(); });
  }
  ypsrig::Result<void> on_deactivate() override {
    return timed(s_, [&] { return in_.deactivate(); });
  }
  ypsrig::Result<void> on_cleanup() override {
    return timed(s_, [&] { return in_.cleanup(); });
  }
  const std::vector<ypsrig::drivers::AxisKind>& axes() const override { return in_.axes(); }
  const ypsrig::drivers::SoftLimits& soft_limits() const override { return in_.soft_limits(); }
  ypsrig::Result<ypsrig::drivers::StageStatus> poll() override {
    return timed(s_, [&] { return in_.poll(); });
  }
  ypsrig::Result<void> home() override {
    return timed(s_, [&] { return in_.home(); });
  }
  ypsrig::Result<void> move_to(const ypsrig::drivers::StagePose& t) override {
    return timed(s_, [&] { return in_.move_to(t); });
  }
  ypsrig::Result<void> stop() override {
    return timed(s_, [&] { return in_.stop(); });
  }
  ypsrig::Result<void> quick_stop() override {
    return timed(s_, [&] { return in_.quick_stop(); });
  }
  ypsrig::Result<void> reset_alarm() override {
    return timed(s_, [&] { return in_.reset_alarm(); });
  }

 private:
  ypsrig::drivers::Stage& in_;
  double& s_;
};

class TimedLeds final : public ypsrig::drivers::LedBank {
 public:
  TimedLeds(ypsrig::drivers::LedBank& inner, double& seconds) : in_(inner), s_(seconds) {}
  std::string name() const override { return in_.name(); }
  ypsrig::Result<void> on_configure() override {
    return timed(s_, [&] { return in_.configure(); });
  }
  ypsrig::Result<void> on_activate() override {
    return timed(s_, [&] { return in_.activate(); });
  }
  ypsrig::Result<void> on_deactivate() override {
    return timed(s_, [&] { return in_.deactivate(); });
  }
  ypsrig::Result<void> on_cleanup() override {
    return timed(s_, [&] { return in_.cleanup(); });
  }
  std::size_t size() const override { return in_.size(); }
  const std::vector<std::string>& led_names() const override { return in_.led_names(); }
  ypsrig::Result<void> set_only(std::size_t i) override {
    return timed(s_, [&] { return in_.set_only(i); });
  }
  ypsrig::Result<void> all_off() override {
    return timed(s_, [&] { return in_.all_off(); });
  }
  ypsrig::Result<std::vector<bool>> read_states() override {
    return timed(s_, [&] { return in_.read_states(); });
  }

 private:
  ypsrig::drivers::LedBank& in_;
  double& s_;
};

class TimedCcd final : public ypsrig::drivers::LinearCcdArray {
 public:
  TimedCcd(ypsrig::drivers::LinearCcdArray& inner, double& seconds) : in_(inner), s_(seconds) {}
  std::string name() const override { return in_.name(); }
  ypsrig::Result<void> on_configure() override {
    return timed(s_, [&] { return in_.configure(); });
  }
  ypsrig::Result<void> on_activate() override {
    return timed(s_, [&] { return in_.activate(); });
  }
  ypsrig::Result<void> on_deactivate() override {
    return timed(s_, [&] { return in_.deactivate(); });
  }
  ypsrig::Result<void> on_cleanup() override {
    return timed(s_, [&] { return in_.cleanup(); });
  }
  std::size_t unit_count() const override { return in_.unit_count(); }
  const ypsrig::solver::CcdGeometry& geometry() const override { return in_.geometry(); }
  ypsrig::drivers::IntegrationLimits integration_limits() const override {
    return in_.integration_limits();
  }
  std::uint16_t full_scale() const override { return in_.full_scale(); }
  ypsrig::Result<void> set_integration_time(ypsrig::drivers::Microseconds t) override {
    return timed(s_, [&] { return in_.set_integration_time(t); });
  }
  ypsrig::drivers::Microseconds integration_time() const override { return in_.integration_time(); }
  ypsrig::Result<ypsrig::drivers::LineSet> capture(ypsrig::drivers::Nanoseconds timeout) override {
    ++captures;
    return timed(s_, [&] { return in_.capture(timeout); });
  }
  long captures = 0;

 private:
  ypsrig::Result<void> on_begin_capture(ypsrig::drivers::Nanoseconds timeout) override {
    ++captures;
    return timed(s_, [&] { return in_.begin_capture(timeout); });
  }
  ypsrig::Result<ypsrig::drivers::LineSet> on_finish_capture(
      ypsrig::drivers::Nanoseconds) override {
    return timed(s_, [&] { return in_.finish_capture(); });
  }
  ypsrig::drivers::LinearCcdArray& in_;
  double& s_;
};

// Resident set now (kB), from /proc/self/statm.
long current_rss_kb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  statm >> pages_total >> pages_resident;
  return pages_resident * (::sysconf(_SC_PAGESIZE) / 1024);
}

double process_cpu_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

constexpr std::int64_t kRunPoses = 10000;
constexpr std::int64_t kRssProbePose = 1000;
constexpr std::int64_t kRssMidPose = 5000;  // shows whether the growth levels off
constexpr double kTargetSeconds = 10.0;     // issue 7

// One measure step of kRunPoses random poses inside the field of view.
void BM_SimRun10000(benchmark::State& state, journal::Durability durability) {
  const auto desc =
      load_rig_file((fs::path(YPSRIG_SOURCE_DIR) / "fixtures/rigs/sim.yaml").string());
  const auto proc = procedure::load_procedure_string(
      "procedure: b\nversion: 1\nsetup:\n  - home: all\nmain:\n  - measure: {name: m, poses: "
      "{random: {count: " +
          std::to_string(kRunPoses) +
          ", seed: 7, inside: field_of_view, x: [-200, 200], y: [-200, 200], z: [0, 180], "
          "yaw_deg: [-170, 170]}}, limits: {point_error_mm: {stat: p95, max: 1000}}}\n",
      "bench.yaml");
  const auto db =
      fs::temp_directory_path() / ("ypsrig-bench-10k-" + std::to_string(::getpid()) + ".db");
  const char* dname = durability == journal::Durability::kPowerLoss ? "full" : "normal";
  for (auto _ : state) {
    for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
    auto devices = build_rig(desc);  // SimClock scale 0
    double stage_s = 0, leds_s = 0, ccd_s = 0;
    TimedStage stage(*devices.stage, stage_s);
    TimedLeds leds(*devices.leds, leds_s);
    TimedCcd ccd(*devices.ccd, ccd_s);
    engine::RigModel model;
    model.sensor = desc.world->sensor_as_built;
    for (const auto& l : desc.leds.leds) model.leds_world_mm.push_back(l.position_world_mm);
    model.T_flange_body = desc.world->T_flange_body;
    model.T_world_base = desc.world->T_world_base;
    engine::HardwareExecutor exec({stage, leds, ccd, *devices.clock}, model);
    auto j = journal::Journal::open(db.string(), durability);
    if (!j || !exec.bring_up()) {
      state.SkipWithError("cannot set up the sim rig");
      return;
    }
    const auto run = *j->begin_run({});
    engine::RunControl control;
    engine::Sequencer seq(proc, exec, *devices.clock, control, &*j, run);
    long rss_probe_peak = 0, rss_probe_now = 0, rss_mid_now = 0;
    double t_probe = 0, dev_probe = 0;
    const auto t0 = Clock::now();
    engine::SequencerOptions opt;
    opt.on_pose = [&](const std::string&, std::int64_t done, std::int64_t) {
      if (done == kRssMidPose) rss_mid_now = current_rss_kb();
      if (done != kRssProbePose) return;
      rss_probe_peak = max_rss_kb();
      rss_probe_now = current_rss_kb();
      t_probe = std::chrono::duration<double>(Clock::now() - t0).count();
      dev_probe = stage_s + leds_s + ccd_s;
    };
    const double cpu0 = process_cpu_seconds();
    const auto rep = seq.run(opt);
    const double total = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu = process_cpu_seconds() - cpu0;
    const long rss_end_peak = max_rss_kb(), rss_end_now = current_rss_kb();
    state.SetIterationTime(total);
    if (rep.outcome != journal::Outcome::kPass) {
      state.SkipWithError(rep.message.c_str());
      return;
    }
    const double n = double(kRunPoses);
    const double devices_s = stage_s + leds_s + ccd_s;
    const double growth_b =
        1024.0 * double(rss_end_now - rss_probe_now) / double(kRunPoses - kRssProbePose);
    // A zero-latency rig's run is the controller's time alone: the run's
    // time minus the time inside the simulated devices (their rendering is
    // the simulation's physics, not the controller's).
    const double zero_latency_s = total - devices_s;
    state.counters["total_s"] = total;
    state.counters["zero_latency_s"] = zero_latency_s;
    state.counters["target_ratio"] = zero_latency_s / kTargetSeconds;
    state.counters["poses_per_s"] = n / total;
    state.counters["overhead_ms_per_pose"] = 1e3 * (total - devices_s) / n;
    state.counters["render_ms_per_pose"] = 1e3 * ccd_s / n;
    state.counters["rss_growth_B_per_pose"] = growth_b;
    std::printf(
        "journal-sync %s: zero-latency rig (controller only): %lld poses in %.2f s, target "
        "%.0f s %s\n"
        "  with the simulator's physics: %.2f s (CPU %.2f s), %.0f poses/s\n"
        "  per pose: %.3f ms total, %.3f ms controller overhead (outside the devices), "
        "%.3f ms in the devices = %.3f ms capture/rendering (%.1f captures) + %.3f ms stage + "
        "%.3f ms LEDs\n"
        "  first %lld poses: %.2f s, %.3f ms overhead per pose\n"
        "  RSS peak %ld kB at pose %lld, %ld kB at pose %lld; current %ld -> %ld (pose %lld) -> "
        "%ld kB: %.1f B per pose\n",
        dname, static_cast<long long>(kRunPoses), zero_latency_s, kTargetSeconds,
        zero_latency_s <= kTargetSeconds ? "met" : "NOT met", total, cpu, n / total,
        1e3 * total / n, 1e3 * (total - devices_s) / n, 1e3 * devices_s / n, 1e3 * ccd_s / n,
        double(ccd.captures) / n, 1e3 * stage_s / n, 1e3 * leds_s / n,
        static_cast<long long>(kRssProbePose), t_probe,
        1e3 * (t_probe - dev_probe) / double(kRssProbePose), rss_probe_peak,
        static_cast<long long>(kRssProbePose), rss_end_peak, static_cast<long long>(kRunPoses),
        rss_probe_now, rss_mid_now, static_cast<long long>(kRssMidPose), rss_end_now, growth_b);
    std::fflush(stdout);
  }
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(db.string() + ext);
}
BENCHMARK_CAPTURE(BM_SimRun10000, journal_sync_normal, journal::Durability::kProcessCrash)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_SimRun10000, journal_sync_full, journal::Durability::kPowerLoss)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();

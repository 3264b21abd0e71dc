// Sample run records for the report tests: a passing, a failing and an
// erroring acceptance run of a three-unit sensor. Deterministic: the pose
// errors come from a fixed-seed mt19937 (its output sequence is specified by
// the standard, unlike the distributions), so goldens are portable.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include "ypsrig/reports/record.hpp"

namespace ypsrig::reports::testing {

enum class Kind { kPassing, kFailing, kErroring };

inline double uniform(std::mt19937& g) {
  return (static_cast<double>(g()) / 4294967296.0) * 2 - 1;
}  // [-1, 1)

inline Phase measure_phase(const std::string& name, int attempt, double error_scale_mm,
                           std::uint32_t seed, std::int64_t t0_ns) {
  std::mt19937 g(seed);
  Phase p;
  p.name = name;
  p.kind = "measure";
  p.group = "main";
  p.attempt = attempt;
  p.start_ns = t0_ns;
  std::int64_t i = 0;
  double worst = 0, sq = 0;
  for (double z : {0.0, 150.0, 300.0})
    for (double y : {-200.0, 0.0, 200.0})
      for (double x : {-200.0, 0.0, 200.0}) {
        PoseSample s;
        s.index = i++;
        s.commanded = {x, y, z, 0, 0, 0};
        s.actual = {x + 0.001 * uniform(g), y + 0.001 * uniform(g), z, 0, 0, 0};
        s.truth = {
            s.actual[AxisKind::kX], s.actual[AxisKind::kY], s.actual[AxisKind::kZ], 1, 0, 0, 0};
        // Error grows with height, as it does on the rig (farther from the LEDs' design height).
        const double k = error_scale_mm * (0.5 + z / 300.0);
        const double a = 0.002 * uniform(g);
        s.solved = {s.truth[0] + k * uniform(g),
                    s.truth[1] + k * uniform(g),
                    s.truth[2] + 2 * k * uniform(g),
                    std::cos(a / 2),
                    std::sin(a / 2),
                    0,
                    0};
        s.status = "ok";
        s.t_ns = t0_ns + s.index * 250000000;
        for (int led = 0; led < 4; ++led)
          for (int unit = 0; unit < 3; ++unit)
            s.observations.push_back({led, unit, 1800 + 400 * uniform(g), "ok", 0.05 * uniform(g)});
        worst = std::max(worst, s.position_error_norm_mm());
        sq += s.position_error_norm_mm() * s.position_error_norm_mm();
        p.poses.push_back(s);
      }
  p.end_ns = t0_ns + i * 250000000 + 1000000;
  const double rms = std::sqrt(sq / static_cast<double>(i));
  Limits max_lim{0.0, 3.0, std::nullopt, 0, 0.3};
  Limits rms_lim{std::nullopt, 1.5, std::nullopt, 0, 0.15};
  auto verdict = [](const Limits& l, double v, Measurement& m) {
    m.outcome = (v <= *l.max) ? Outcome::kPass : Outcome::kFail;
    m.marginal = m.outcome == Outcome::kPass && v > *l.max - l.marginal;
  };
  Measurement m1{"point_error_max_mm", worst, unit_for("mm"), max_lim, "max", "",
                 Outcome::kUnset,      false, attempt - 1};
  verdict(max_lim, worst, m1);
  Measurement m2{"point_error_rms_mm", rms,   unit_for("mm"), rms_lim, "rms", "",
                 Outcome::kUnset,      false, attempt - 1};
  verdict(rms_lim, rms, m2);
  p.measurements = {m1, m2};
  p.outcome = (m1.outcome == Outcome::kPass && m2.outcome == Outcome::kPass) ? Outcome::kPass
                                                                             : Outcome::kFail;
  return p;
}

// A teardown step the run never reached (as the loader records one).
inline Phase never_ran(const std::string& name) {
  Phase p;
  p.name = name;
  p.kind = "home";
  p.group = "teardown";
  p.attempt = 0;
  p.outcome = Outcome::kSkip;
  p.message = "not run: the run ended before this step";
  return p;
}

inline Record sample_record(Kind kind) {
  Record r;
  r.dut_id = kind == Kind::kPassing ? "YPS-0001" : kind == Kind::kFailing ? "YPS-0002" : "YPS-0003";
  r.station_id = "bench-1";
  r.start_time_millis = 1797062400000;  // 2026-12-12T08:00:00Z
  r.metadata = {{"procedure", "yps-acceptance"},
                {"procedure_version", "1.0"},
                {"operator", "A. Tester <qa&co>"},
                {"software_version", "0.1.0"},
                {"procedure_sha256", std::string(64, 'a')},
                {"rig_sha256", std::string(64, 'b')},
                {"run_id", "7"}};
  r.attachments = {{"procedure", "procedures/acceptance.yaml", "application/yaml",
                    std::string(64, 'a'), 1234, std::string(40, 'f'), "", 0}};
  r.leds_world_mm = {{-300, -300, 2000}, {300, -300, 2000}, {300, 300, 2000}, {-300, 300, 2000}};
  for (int u = 0; u < 3; ++u)
    r.sensor_units.push_back({"unit " + std::to_string(u + 1),
                              "physical",
                              {{"theta_deg", 270.0 + 120 * u - (u ? 360 : 0)},
                               {"c_mm", 55.4},
                               {"f_mm", 38.0 + 0.01 * u},
                               {"k3_per_mm2", 0.0}},
                              0.04 + 0.005 * u,
                              60 + u});
  r.sensor_models = {{"calibration", "", 0, "runs/calibration.yaml", std::string(64, 'c'),
                      "2026-12-11T16:00:00Z", "physical", 180, "ok", "", true, r.sensor_units}};
  r.placements = {{"rig", "", 0, {0, 0, 85, 1, 0, 0, 0}, {0, 0, 0, 1, 0, 0, 0}, kNaN},
                  {"register",
                   "registration",
                   1,
                   {0.35, -0.22, 85.4, 0.9999999, 0.0004, -0.0003, 0.0001},
                   {2.5, -1.8, 0.6, 1, 0, 0, 0},
                   0.031}};
  r.metadata["calibration_source"] = "calibration";
  r.metadata["calibration_path"] = "runs/calibration.yaml";
  r.metadata["calibration_sha256"] = std::string(64, 'c');

  Phase home;
  home.name = "home";
  home.kind = "home";
  home.group = "setup";
  home.outcome = Outcome::kPass;
  home.start_ns = 0;
  home.end_ns = 1500000000;
  r.phases.push_back(home);

  if (kind == Kind::kErroring) {
    Phase m = measure_phase("accuracy", 1, 0.4, 11, 2000000000);
    m.poses.resize(4);
    m.measurements.clear();
    m.outcome = Outcome::kError;
    m.message = "stage: following error on axis z (\"x\" > 0.5 mm)";
    m.end_ns = 3000000000;
    r.phases.push_back(m);
    r.outcome = Outcome::kError;
    r.outcome_details = {{"ERROR", m.message}};
  } else {
    const double scale = kind == Kind::kPassing ? 0.4 : 2.5;
    Phase first = measure_phase("accuracy", 1, scale, 11, 2000000000);
    r.phases.push_back(first);
    if (kind == Kind::kFailing) {
      // A retry that fails again.
      r.phases.push_back(measure_phase("accuracy", 2, scale, 12, 9000000000));
      r.phases.back().poses[5].solved = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
      r.phases.back().poses[5].status = "too few readings";
      r.outcome = Outcome::kFail;
      r.outcome_details = {{"FAIL", "accuracy: point_error_max_mm outside [0, 3]"}};
    } else {
      r.outcome = Outcome::kPass;
    }
  }
  r.end_time_millis = r.start_time_millis + r.phases.back().end_ns / 1000000;
  // Wall time as the loader estimates it from the station clock.
  for (auto& p : r.phases) {
    p.start_time_millis = r.start_time_millis + p.start_ns / 1000000;
    p.end_time_millis = r.start_time_millis + p.end_ns / 1000000;
    p.wall_time_estimated = true;
  }
  r.log_records = {{LogLevel::kInfo, "ypsrig.phase.serial", "prompt 'serial': answer 'YPS-0002'",
                    r.start_time_millis},
                   {LogLevel::kWarning, "ypsrig.phase.accuracy",
                    "retrying accuracy in 1 s (attempt 2 of 2)", r.start_time_millis + 8000},
                   {LogLevel::kInfo, "ypsrig.run",
                    std::string("run finished: ") + to_string(r.outcome), r.end_time_millis}};
  return r;
}

}  // namespace ypsrig::reports::testing

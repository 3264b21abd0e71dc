// paper_tables — the paper's Table 2 and a Table 3-style comparison, simulated.
//
// Table 2: lcoef4 L coefficients per CCD fitted on simulated data of the
// paper's prototype in a setup like the paper's (7 LEDs near 1930-1965 mm,
// moved 3 times = 21 calibration points; 10 test points), 0.05 px noise.
// Table 3: mean |error| and RMS error per axis over the 10 test points for
// lcoef4, dlt7 and physical calibration of an as-built sensor (0.3 deg tilts,
// 0.3 deg azimuth, 1 % f, 0.2 mm offsets, 10 um distortion at the CCD ends),
// next to the noise-only floor (reconstruction with the true parameters).
// Everything is seeded; the output is reproducible.
//
// Usage: paper_tables [--fixture DIR]   (DIR: also write the example points
// and observations CSVs of fixtures/calibration/)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/reconstruction.hpp"

using namespace ypsrig::solver;

namespace {

constexpr double kSigmaPx = 0.05;

struct Design {
  const char* name;
  std::vector<Vec3> calibration, test;
};

// 7 LEDs on a bar at 3 placements; heights per placement as listed, each LED
// a few mm off (the paper's points spread 1927-1966 mm).
Design make_design(const char* name, const std::vector<double>& heights, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-3, 3), ur(0, 1), ua(0, 2 * kPi);
  Design d{name, {}, {}};
  for (std::size_t h = 0; h < heights.size(); ++h)
    for (int k = 0; k < 7; ++k) {
      const double z = heights[h] + jitter(rng), s = z / 2000.0;
      const double a = 2 * kPi * k / 7 + 0.4 * static_cast<double>(h),
                   r = (k == 0 ? 20.0 : 260.0 + 50.0 * k) * s;
      d.calibration.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  const double zlo = heights.front(), zhi = heights.back();
  for (int k = 0; k < 10; ++k) {
    const double z = zlo + (zhi - zlo) * ur(rng), r = 450.0 * (z / 2000.0) * std::sqrt(ur(rng)),
                 a = ua(rng);
    d.test.emplace_back(r * std::cos(a), r * std::sin(a), z);
  }
  return d;
}

struct AxisStats {
  Vec3 sum_abs = Vec3::Zero(), sum_sq = Vec3::Zero();
  int n = 0;
  void add(const Vec3& e) {
    sum_abs += e.cwiseAbs();
    sum_sq += e.cwiseProduct(e);
    ++n;
  }
  Vec3 mean_abs() const { return sum_abs / n; }
  Vec3 rms() const { return (sum_sq / n).cwiseSqrt(); }
  double rms3() const { return std::sqrt(sum_sq.sum() / n); }
};

void print_row(const char* label, const AxisStats& s) {
  const Vec3 m = s.mean_abs(), r = s.rms();
  std::printf("  %-10s %7.3f %7.3f %7.3f   %7.3f %7.3f %7.3f   %7.3f\n", label, m.x(), m.y(), m.z(),
              r.x(), r.y(), r.z(), s.rms3());
}

void table2(const Sensor& truth, const Design& d, const char* title, unsigned long long seed) {
  const auto pts = synthetic_points(truth, d.calibration, kSigmaPx, seed);
  const auto cal = calibrate_sensor(paper_prototype_sensor(), pts, UnitModelKind::kLcoef4);
  if (!cal) {
    std::printf("%s: %s\n", title, cal.error().describe().c_str());
    return;
  }
  std::printf("%s\n  %-6s %10s %10s %10s %10s %8s\n", title, "", "L1", "L2", "L3", "L4", "rms_px");
  for (std::size_t i = 0; i < cal->units.size(); ++i) {
    const auto& L = cal->units[i].model.lcoef4()->L;
    std::printf("  CCD%zu   %10.4f %10.4f %10.5f %10.2f %8.3f\n", i + 1, L[0], L[1], L[2], L[3],
                cal->units[i].rms_px);
  }
  std::printf("  design: %s\n", to_string(cal->design.verdict));
}

// One seeded trial per model: calibrate on d.calibration, reconstruct d.test.
void table3(const Design& d, int trials, bool per_point) {
  const Sensor nominal = paper_prototype_sensor();
  const UnitModelKind kinds[] = {UnitModelKind::kLcoef4, UnitModelKind::kDlt7,
                                 UnitModelKind::kPhysical};
  AxisStats stats[3], floor;
  int verdicts[3][3] = {};
  double seconds[3] = {};
  ReconstructionOptions ro;
  ro.sigma_y_mm = kSigmaPx * nominal.ccd.pitch_mm;
  for (int t = 0; t < trials; ++t) {
    const auto seed = 4000ull + static_cast<unsigned long long>(t);
    const Sensor truth = as_built_sensor(nominal, {}, seed);
    const auto cal_pts = synthetic_points(truth, d.calibration, kSigmaPx, seed * 3 + 1);
    const auto test_pts = synthetic_points(truth, d.test, kSigmaPx, seed * 3 + 2);
    std::vector<Sensor> fitted;
    for (int k = 0; k < 3; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto cal = calibrate_sensor(nominal, cal_pts, kinds[k]);
      seconds[k] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!cal) {
        std::printf("  %s: %s\n", to_string(kinds[k]), cal.error().describe().c_str());
        return;
      }
      ++verdicts[k][static_cast<int>(cal->design.verdict)];
      fitted.push_back(cal->sensor);
    }
    if (per_point && t == 0)
      std::printf(
          "  trial 0, |error| per test point (mm):\n  %8s %8s %8s |  lcoef4 dX  dY   dZ  |  dlt7 "
          "dX  dY   dZ  "
          "| physical dX dY  dZ\n",
          "X", "Y", "Z");
    for (const auto& tp : test_pts) {
      const auto rt = reconstruct(truth, tp.y_mm, ro);
      if (rt.status != ReconstructionStatus::kOk) continue;
      floor.add(rt.p_body - tp.p_body_mm);
      Vec3 e[3];
      for (int k = 0; k < 3; ++k) {
        const auto r = reconstruct(fitted[static_cast<std::size_t>(k)], tp.y_mm, ro);
        e[k] = r.p_body - tp.p_body_mm;
        stats[k].add(e[k]);
      }
      if (per_point && t == 0)
        std::printf(
            "  %8.1f %8.1f %8.1f | %5.2f %5.2f %5.2f | %5.2f %5.2f %5.2f | %5.2f %5.2f %5.2f\n",
            tp.p_body_mm.x(), tp.p_body_mm.y(), tp.p_body_mm.z(), std::abs(e[0].x()),
            std::abs(e[0].y()), std::abs(e[0].z()), std::abs(e[1].x()), std::abs(e[1].y()),
            std::abs(e[1].z()), std::abs(e[2].x()), std::abs(e[2].y()), std::abs(e[2].z()));
    }
  }
  std::printf(
      "  over %d trial(s) x %zu test points (mm):\n  %-10s %7s %7s %7s   %7s %7s %7s   %7s\n",
      trials, d.test.size(), "model", "mean|X|", "mean|Y|", "mean|Z|", "rms X", "rms Y", "rms Z",
      "rms 3D");
  for (int k = 0; k < 3; ++k) print_row(to_string(kinds[k]), stats[k]);
  print_row("true", floor);
  std::printf("  physical / floor (3D RMS): %.3f\n", stats[2].rms3() / floor.rms3());
  for (int k = 0; k < 3; ++k)
    std::printf(
        "  %-9s design verdicts ok/warning/insufficient: %d/%d/%d; mean fit time %.2f ms per "
        "sensor\n",
        to_string(kinds[k]), verdicts[k][0], verdicts[k][1], verdicts[k][2],
        1e3 * seconds[k] / trials);
}

void write_fixture(const std::string& dir, const Design& d) {
  const Sensor truth = as_built_sensor(paper_prototype_sensor(), {}, 2026);
  const auto cal_pts = synthetic_points(truth, d.calibration, kSigmaPx, 2027);
  const auto test_pts = synthetic_points(truth, d.test, kSigmaPx, 2028);
  using ypsrig::rig::csv_number;
  std::ofstream pts(dir + "/points.csv"), obs(dir + "/observations.csv"),
      gt(dir + "/observations_truth.csv");
  pts << "X,Y,Z,u1,u2,u3\n";
  for (const auto& p : cal_pts) {
    pts << csv_number(p.p_body_mm.x()) << "," << csv_number(p.p_body_mm.y()) << ","
        << csv_number(p.p_body_mm.z());
    for (const auto& y : p.y_mm) pts << "," << (y ? csv_number(truth.ccd.u_from_y(*y)) : "nan");
    pts << "\n";
  }
  obs << "id,u1,u2,u3\n";
  gt << "id,X,Y,Z\n";
  for (std::size_t k = 0; k < test_pts.size(); ++k) {
    obs << "t" << k + 1;
    for (const auto& y : test_pts[k].y_mm)
      obs << "," << (y ? csv_number(truth.ccd.u_from_y(*y)) : "nan");
    obs << "\n";
    const Vec3& p = test_pts[k].p_body_mm;
    gt << "t" << k + 1 << "," << csv_number(p.x()) << "," << csv_number(p.y()) << ","
       << csv_number(p.z()) << "\n";
  }
  std::printf(
      "wrote %s/points.csv, observations.csv, observations_truth.csv (as-built seed 2026)\n",
      dir.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const Design paper =
      make_design("paper-like: 3 placements at ~1930, ~1956, ~1964 mm", {1930, 1956, 1964}, 7);
  const Design wide = make_design("three heights 1600 / 2000 / 2400 mm", {1600, 2000, 2400}, 8);
  if (argc == 3 && std::string(argv[1]) == "--fixture") {
    write_fixture(argv[2], wide);
    return 0;
  }
  std::printf("Simulated with image noise %.2f px (TCD1304, 8 um pitch), seeded.\n\n", kSigmaPx);
  std::printf(
      "Table 2 (paper): CCD1 (0, 0.99, -0.0001, 55.71); CCD2 (0.8776, 0.5058, -0.0005, 55.35) "
      "[sign of L1, "
      "L2 wrong, SENSOR_MODEL.md]; CCD3 (0.8708, -0.4991, -0.0003, 55.30)\n");
  table2(paper_prototype_sensor(), paper, "Table 2, nominal prototype, paper-like design:", 11);
  table2(as_built_sensor(paper_prototype_sensor(), {}, 4000), paper,
         "Table 2, as-built sensor (trial 0 below), paper-like design:", 11);
  std::printf(
      "\nTable 3 (paper, lcoef4): mean error 1.2 / 1.2 / 2.3 mm, 'mean square error' 0.5 / 0.6 / "
      "1.0 mm "
      "(X / Y / Z)\n");
  for (const Design* d : {&paper, &wide}) {
    std::printf("\nTable 3-style, as-built sensor, %s\n", d->name);
    table3(*d, 1, d == &paper);
    table3(*d, 50, false);
  }
  return 0;
}

#include "ypsrig/reports/record.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>

namespace ypsrig::reports {

Unit unit_for(const std::string& suffix) {
  // UNECE Recommendation 20 codes (the ones OpenHTF's units module uses).
  static const std::map<std::string, std::pair<std::string, std::string>> kUnits = {
      {"mm", {"millimetre", "MMT"}},
      {"m", {"metre", "MTR"}},
      {"um", {"micrometre", "4H"}},
      {"deg", {"degree [unit of angle]", "DD"}},
      {"rad", {"radian", "C81"}},
      {"mrad", {"milliradian", "C25"}},
      {"s", {"second [unit of time]", "SEC"}},
      {"ms", {"millisecond", "C26"}},
      {"%", {"percent", "P1"}},
      {"px", {"pixel", "E37"}},
      {"V", {"volt", "VLT"}},
      {"A", {"ampere", "AMP"}},
      // Counts (LEDs seen, poses, SNR, ADC counts) are dimensionless.
      {"1", {"one", "C62"}},
      {"counts", {"one", "C62"}},
  };
  if (suffix.empty()) return {};
  const auto it = kUnits.find(suffix);
  if (it == kUnits.end()) return {suffix, "", suffix};
  return {it->second.first, it->second.second, suffix};
}

namespace {
// A derived bound (equals +/- tolerance, bound -/+ marginal band) to 12
// significant digits, so that 3 - 0.2 reads "2.8", not "2.8000000000000003".
std::string bound_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}
}  // namespace

namespace {
// OpenHTF's InRange text: "lo <= Marginal:lo+band <= x <= Marginal:hi-band <= hi".
std::string in_range(const std::optional<std::string>& lo, const std::optional<std::string>& mlo,
                     const std::optional<std::string>& mhi, const std::optional<std::string>& hi) {
  std::string s;
  if (lo) s += *lo + " <= ";
  if (mlo) s += "Marginal:" + *mlo + " <= ";
  s += "x";
  if (mhi) s += " <= Marginal:" + *mhi;
  if (hi) s += " <= " + *hi;
  return s;
}
}  // namespace

std::vector<std::string> Limits::validators() const {
  using S = std::optional<std::string>;
  const bool m = marginal > 0;
  std::vector<std::string> v;
  if (equals) {
    if (tolerance == 0)
      v.push_back("x == " + format_double(*equals));
    else
      v.push_back(in_range(bound_text(*equals - tolerance),
                           m ? S(bound_text(*equals - tolerance + marginal)) : S(),
                           m ? S(bound_text(*equals + tolerance - marginal)) : S(),
                           bound_text(*equals + tolerance)));
  }
  if (min || max)
    v.push_back(in_range(
        min ? S(format_double(*min)) : S(), min && m ? S(bound_text(*min + marginal)) : S(),
        max && m ? S(bound_text(*max - marginal)) : S(), max ? S(format_double(*max)) : S()));
  return v;
}

std::string Limits::describe() const {
  if (empty()) return "none";
  std::string s;
  if (equals) s = "== " + format_double(*equals) + " \u00b1 " + format_double(tolerance);
  if (min || max) {
    if (!s.empty()) s += ", ";
    if (min && max)
      s += "[" + format_double(*min) + ", " + format_double(*max) + "]";
    else if (min)
      s += ">= " + format_double(*min);
    else
      s += "<= " + format_double(*max);
  }
  return s;
}

bool PoseSample::solved_ok() const {
  return std::isfinite(solved[0]) && status == "ok";
}

std::array<double, 3> PoseSample::position_error_mm() const {
  if (!std::isfinite(solved[0]) || !std::isfinite(truth[0])) return {kNaN, kNaN, kNaN};
  return {solved[0] - truth[0], solved[1] - truth[1], solved[2] - truth[2]};
}

double PoseSample::position_error_norm_mm() const {
  const auto e = position_error_mm();
  return std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

double PoseSample::rotation_error_rad() const {
  if (!std::isfinite(solved[3]) || !std::isfinite(truth[3])) return kNaN;
  // |<q_truth, q_solved>| = cos(angle / 2) for unit quaternions.
  double d = 0;
  for (int i = 3; i < 7; ++i) d += truth[i] * solved[i];
  d = std::min(1.0, std::abs(d));
  return 2 * std::acos(d);
}

std::optional<solver::PoseErrorStatistics> phase_statistics(const Phase& p) {
  // A repeat's poses follow the plan again: the plan size is the count of repeat 0.
  std::int64_t plan = 0;
  for (const auto& s : p.poses) plan += s.repeat == 0 ? 1 : 0;
  std::vector<solver::MeasuredPose> poses;
  const auto rigid = [](const Pose& q) {
    return solver::Rigid{solver::Quat(q[3], q[4], q[5], q[6]).normalized().toRotationMatrix(),
                         solver::Vec3(q[0], q[1], q[2])};
  };
  for (const auto& s : p.poses) {
    if (!s.solved_ok() || !std::isfinite(s.truth[0]) || !std::isfinite(s.truth[3])) continue;
    poses.push_back({rigid(s.truth), rigid(s.solved), plan > 0 ? s.index % plan : s.index});
  }
  if (poses.empty()) return std::nullopt;
  return solver::pose_error_statistics(poses, kDepthBandMm);
}

bool Record::marginal() const {
  for (const auto& p : phases)
    for (const auto& m : p.measurements)
      if (m.marginal) return true;
  return false;
}

std::string format_double(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace ypsrig::reports

#include "ypsrig/solver/pose_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <boost/math/distributions/chi_squared.hpp>

namespace ypsrig::solver {

namespace {

double translation_error(const MeasuredPose& p) {
  return (p.T_solved.t - p.T_ref.t).norm();
}

double rotation_error_deg(const MeasuredPose& p) {
  return rad2deg(rotation_vector(p.T_ref.R.transpose() * p.T_solved.R).norm());
}

}  // namespace

ErrorSummary summarize(std::vector<double> v) {
  ErrorSummary s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0.0;
  std::sort(v.begin(), v.end());
  s.max = v.back();
  // Nearest rank: the smallest value with at least 95 % of the samples at or below it.
  const auto rank = static_cast<std::size_t>(std::ceil(0.95 * double(v.size())));
  s.p95 = v[std::max<std::size_t>(rank, 1) - 1];
  return s;
}

PoseErrorStatistics pose_error_statistics(const std::vector<MeasuredPose>& poses, double band_mm) {
  PoseErrorStatistics out;
  std::vector<double> te, re;
  std::map<long long, std::pair<std::vector<double>, std::vector<double>>> bands;
  for (const auto& p : poses) {
    te.push_back(translation_error(p));
    re.push_back(rotation_error_deg(p));
    auto& b = bands[static_cast<long long>(std::floor(p.T_ref.t.z() / band_mm))];
    b.first.push_back(te.back());
    b.second.push_back(re.back());
  }
  out.translation_mm = summarize(te);
  out.rotation_deg = summarize(re);
  for (const auto& [k, b] : bands)
    out.depth_bands.push_back(
        {double(k) * band_mm, double(k + 1) * band_mm, summarize(b.first), summarize(b.second)});

  std::vector<double> rd, ra;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const auto& a = poses[i - 1];
    const auto& b = poses[i];
    rd.push_back(std::abs((b.T_solved.t - a.T_solved.t).norm() - (b.T_ref.t - a.T_ref.t).norm()));
    ra.push_back(rad2deg(std::abs(rotation_angle_between(a.T_solved.R, b.T_solved.R) -
                                  rotation_angle_between(a.T_ref.R, b.T_ref.R))));
  }
  out.relative_distance_mm = summarize(rd);
  out.relative_angle_deg = summarize(ra);

  std::map<std::int64_t, std::vector<const MeasuredPose*>> by_plan;
  for (const auto& p : poses) by_plan[p.plan_index].push_back(&p);
  for (const auto& [k, ps] : by_plan) {
    if (ps.size() < 2) continue;
    Vec3 mean = Vec3::Zero();
    for (const auto* p : ps) mean += p->T_solved.t;
    mean /= double(ps.size());
    // Attitudes about the first one's: small angles average as vectors.
    Vec3 w_mean = Vec3::Zero();
    std::vector<Vec3> w;
    for (const auto* p : ps) {
      w.push_back(rotation_vector(ps.front()->T_solved.R.transpose() * p->T_solved.R));
      w_mean += w.back();
    }
    w_mean /= double(ps.size());
    double sp = 0, sa = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      sp += (ps[i]->T_solved.t - mean).squaredNorm();
      sa += (w[i] - w_mean).squaredNorm();
    }
    out.repeatability.push_back({k, static_cast<int>(ps.size()), std::sqrt(sp / double(ps.size())),
                                 rad2deg(std::sqrt(sa / double(ps.size())))});
  }
  return out;
}

StageRepeatability stage_repeatability(const std::vector<RepeatScatter>& poses,
                                       double confidence) {
  StageRepeatability r;
  double m2 = 0, trace = 0;
  int samples = 0;
  for (const auto& p : poses) {
    if (p.n < 2) continue;
    r.dof += 3 * (p.n - 1);
    m2 += p.m2;
    trace += p.noise_trace_sum;
    samples += p.n;
  }
  if (r.dof == 0) return r;
  const double scatter2 = m2 / double(r.dof);
  const double noise2 = trace / double(samples) / 3.0;
  r.scatter = std::sqrt(scatter2);
  r.noise = std::sqrt(noise2);
  r.estimate = std::sqrt(std::max(0.0, scatter2 - noise2));
  // scatter2 dof / sigma2 ~ chi2(dof): sigma2 <= scatter2 dof / chi2_{1-confidence}(dof).
  const double low = boost::math::quantile(boost::math::chi_squared(r.dof), 1.0 - confidence);
  r.upper = std::sqrt(std::max(0.0, scatter2 * double(r.dof) / low - noise2));
  return r;
}

}  // namespace ypsrig::solver

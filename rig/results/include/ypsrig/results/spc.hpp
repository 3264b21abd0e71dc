// Statistical process control of one measurand over time: an individuals
// chart (Montgomery, Introduction to Statistical Quality Control, ch. 6.4).
//
// Within sigma: mean moving range / d2 (d2 = 1.128 for ranges of two);
// overall sigma: the sample standard deviation (n - 1). The chart's centre
// line and control limits (centre ± 3 within-sigma) and the run rules use
// the baseline: the first `baseline` measured values (phase I: a period known
// to be in control; 0 = all values), so a drift after it stands out instead
// of moving the centre. Capability against the
// specification limits (the measurement's limits): Cp = (USL - LSL) / 6σw,
// Cpk = min(USL - mean, mean - LSL) / 3σw (one-sided with one limit, Cp then
// NaN); Pp, Ppk the same with the overall sigma. Yield: passing samples /
// all samples (a sample not measured counts, as a failure unless it passed).
// Run rules (Western Electric, zones of the baseline's within-sigma around
// its centre), each
// flagged at the sample that completes it:
//   1: one sample beyond 3σ;   2: 2 of 3 successive beyond 2σ, same side;
//   3: 4 of 5 beyond 1σ, same side;   4: 8 successive on one side of the mean.
// Statistics use the measured (finite) values only, in time order; NaN where
// undefined (fewer than two values, a zero sigma, a missing limit).
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "ypsrig/results/query.hpp"

namespace ypsrig::results {

inline constexpr double kD2ForRangesOfTwo = 1.128;

struct RuleViolation {
  int rule = 0;            // 1..4 as above
  std::size_t sample = 0;  // index into the samples given
};

struct SpcSummary {
  std::size_t samples = 0, measured = 0;
  double mean = 0, sigma_overall = 0, sigma_within = 0;  // of all measured values
  std::size_t baseline = 0;                              // values the chart's limits come from
  double center = 0, ucl = 0, lcl = 0;                   // centre line, control limits
  double lsl = 0, usl = 0;  // specification limits (the latest sample's), NaN when none
  double cp = 0, cpk = 0, pp = 0, ppk = 0;
  double yield = 0;                       // 0..1
  std::vector<RuleViolation> violations;  // by sample, then rule
};

SpcSummary spc_summary(const std::vector<SpcSample>& samples, std::size_t baseline = 0);
const char* rule_text(int rule);

// `ypsrig results spc` output: JSON (the summary, the violations with their
// run UUID and time, the samples) and a self-contained HTML page with the
// control chart as inline SVG.
std::string spc_json(const SpcQuery& q, const std::vector<SpcSample>& samples, const SpcSummary& s);
std::string spc_html(const SpcQuery& q, const std::vector<SpcSample>& samples, const SpcSummary& s);

}  // namespace ypsrig::results

#include "ypsrig/rig/procedure/procedure.hpp"

#include <array>
#include <type_traits>

namespace ypsrig::rig::procedure {

const char* to_string(Statistic s) {
  switch (s) {
    case Statistic::kMax:
      return "max";
    case Statistic::kMin:
      return "min";
    case Statistic::kMean:
      return "mean";
    case Statistic::kRms:
      return "rms";
    case Statistic::kP95:
      return "p95";
    case Statistic::kCount:
      return "count";
  }
  return "?";
}

const char* to_string(OnExhausted o) {
  switch (o) {
    case OnExhausted::kFail:
      return "fail";
    case OnExhausted::kError:
      return "error";
    case OnExhausted::kAbort:
      return "abort";
    case OnExhausted::kContinue:
      return "continue";
  }
  return "?";
}

const char* to_string(CalibrationModel m) {
  switch (m) {
    case CalibrationModel::kPhysical:
      return "physical";
    case CalibrationModel::kDlt7:
      return "dlt7";
    case CalibrationModel::kLcoef4:
      return "lcoef4";
  }
  return "?";
}

namespace {

constexpr std::array<MetricInfo, kMetricCount> kCatalogue = {{
    {Metric::kPointError, "point_error_mm", "mm", Statistic::kMax, kInMeasure,
     "distance between each reconstructed LED and its ground truth in the body frame"},
    {Metric::kPointErrorX, "point_error_x_mm", "mm", Statistic::kMax, kInMeasure,
     "|X error| of each reconstructed LED"},
    {Metric::kPointErrorY, "point_error_y_mm", "mm", Statistic::kMax, kInMeasure,
     "|Y error| of each reconstructed LED"},
    {Metric::kPointErrorZ, "point_error_z_mm", "mm", Statistic::kMax, kInMeasure,
     "|Z error| of each reconstructed LED"},
    {Metric::kPositionError, "position_error_mm", "mm", Statistic::kMax, kInMeasure,
     "distance between the solved and the true sensor origin in the world"},
    {Metric::kAttitudeError, "attitude_error_deg", "deg", Statistic::kMax, kInMeasure,
     "angle of R_solved^T R_true per pose"},
    {Metric::kPointRepeatability, "point_repeatability_mm", "mm", Statistic::kMax, kInMeasure,
     "RMS spread of each LED's reconstruction over the repeats of one pose"},
    {Metric::kPositionRepeatability, "position_repeatability_mm", "mm", Statistic::kMax, kInMeasure,
     "RMS spread of the solved position over the repeats of one pose"},
    {Metric::kLedsSeen, "leds_seen", "1", Statistic::kMin, kInMeasure | kInCheck,
     "LEDs with a valid reading on every unit, per pose"},
    {Metric::kImageRms, "image_rms_px", "px", Statistic::kMax, kInMeasure,
     "RMS image residual of the pose solve"},
    {Metric::kValidPoses, "valid_poses", "1", Statistic::kCount,
     kInMeasure | kInCalibrate | kInRegister, "poses that gave a solution"},
    {Metric::kCalibrationRms, "calibration_rms_px", "px", Statistic::kMax, kInCalibrate,
     "RMS image residual of the calibration fit"},
    {Metric::kRegistrationRms, "registration_rms_mm", "mm", Statistic::kMax, kInRegister,
     "RMS point residual of the X/Y registration"},
    {Metric::kDarkLevel, "dark_level_counts", "counts", Statistic::kMax, kInCheck,
     "mean dark-line level per unit (inverted ADC counts)"},
    {Metric::kPeakSnr, "peak_snr", "1", Statistic::kMin, kInCheck,
     "signal-to-noise of each LED's line image"},
    {Metric::kDynamicPositionError, "dynamic_position_error_mm", "mm", Statistic::kRms, kInTrack,
     "distance between the tracked and the true sensor origin at each flash (after settle_s)"},
    {Metric::kDynamicAttitudeError, "dynamic_attitude_error_deg", "deg", Statistic::kRms, kInTrack,
     "angle of R_tracked^T R_true at each flash (after settle_s)"},
    {Metric::kLatency, "latency_ms", "ms", Statistic::kP95, kInTrack,
     "time from a flash's mid-exposure to its pose being available"},
    {Metric::kTrackRejected, "track_rejected_flashes", "1", Statistic::kMax, kInTrack,
     "flashes the filter did not use: acquiring, gated as outliers, coasted, lost, bad input"},
    {Metric::kTimestampOffset, "timestamp_offset_ms", "ms", Statistic::kMean, kInTrack,
     "how late the flashes' timestamps are against the stage's clock: the least-squares fit of "
     "the dynamic errors to -offset x the true velocity (linear and angular)"},
    {Metric::kSurveyRms, "survey_rms_px", "px", Statistic::kMax, kInSurvey,
     "RMS reading residual of the LED re-survey fit"},
    {Metric::kLedShift, "led_shift_mm", "mm", Statistic::kMax, kInSurvey,
     "|re-surveyed - surveyed| position of each LED"},
    {Metric::kLedsResurveyed, "leds_resurveyed", "1", Statistic::kMin, kInSurvey,
     "LEDs re-surveyed from readings (one sample: the count)"},
    {Metric::kStageRepeatability, "stage_repeatability_mm", "mm", Statistic::kMax, kInMeasure,
     "the stage's repeatability (1 sigma per axis) that the sensor can vouch for: the upper 95 % "
     "bound of the position errors' scatter over the repeats, less the image noise the solver's "
     "covariance explains (repeat >= 2; one sample per step)"},
    {Metric::kStageRepeatabilityAttitude, "stage_repeatability_deg", "deg", Statistic::kMax,
     kInMeasure,
     "the same for the attitude errors (rotation vectors in the body frame, per axis)"},
}};

// The catalogue is indexed by Metric.
constexpr bool in_metric_order() {
  for (std::size_t i = 0; i < kCatalogue.size(); ++i)
    if (static_cast<std::size_t>(kCatalogue[i].id) != i) return false;
  return true;
}
static_assert(in_metric_order(), "kCatalogue lists every Metric once, in enum order");

}  // namespace

std::span<const MetricInfo> metric_catalogue() {
  return kCatalogue;
}

const MetricInfo& metric_info(Metric m) {
  return kCatalogue[static_cast<std::size_t>(m)];
}

const MetricInfo* find_metric(const std::string& key) {
  for (const auto& m : metric_catalogue())
    if (key == m.key) return &m;
  return nullptr;
}

const char* Step::kind() const {
  return std::visit(
      [](const auto& b) -> const char* {
        using T = std::decay_t<decltype(b)>;
        if constexpr (std::is_same_v<T, HomeStep>)
          return "home";
        else if constexpr (std::is_same_v<T, LedsStep>)
          return "leds";
        else if constexpr (std::is_same_v<T, MeasureStep>)
          return "measure";
        else if constexpr (std::is_same_v<T, CalibrateStep>)
          return "calibrate";
        else if constexpr (std::is_same_v<T, RegisterStep>)
          return "register";
        else if constexpr (std::is_same_v<T, CheckStep>)
          return "check";
        else if constexpr (std::is_same_v<T, TrackStep>)
          return "track";
        else if constexpr (std::is_same_v<T, SurveyStep>)
          return "survey";
        else if constexpr (std::is_same_v<T, PromptStep>)
          return "prompt";
        else if constexpr (std::is_same_v<T, WaitStep>)
          return "wait";
        else
          return "group";
      },
      body);
}

}  // namespace ypsrig::rig::procedure

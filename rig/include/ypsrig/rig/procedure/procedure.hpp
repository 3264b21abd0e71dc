// The procedure language's data model (procedures/README.md is the manual).
//
// A Procedure is what a procedure file says, fully parsed and checked for
// everything that does not depend on the rig: keys, types, limits, pose-plan
// shapes, retry settings. What depends on the rig (soft limits, which LEDs are
// visible) is checked by `check_against_rig` (pose_plan.hpp) before the stage
// moves. Every element keeps the SourceLocation it came from, so a later
// check can still name file:line:column.
//
// Units: poses hold millimetres and radians (files use degrees, keys *_deg);
// durations are std::chrono. Value types; thread-safe to share once built.
#pragma once

#include <array>
#include <chrono>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "ypsrig/foundation/axis.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/procedure/limits.hpp"

namespace ypsrig::rig::procedure {

// ---- stage axes and poses -------------------------------------------------

// The axes a procedure may command are foundation's AxisKind (the rig file
// says which the stage has) and a pose is a StagePose (mm, rad); axes a plan
// does not mention are 0. A file names an axis by file_key() ("x", "y", "z"
// in mm, "yaw_deg", "pitch_deg", "roll_deg" in degrees; radians in the pose).

// One expanded pose with where it came from (list item, CSV row, grid node).
struct PlannedPose {
  StagePose target;
  SourceLocation where;
};

// ---- pose plans -----------------------------------------------------------

// `list`: explicit poses, as rows in the order of `axes` or as mappings.
struct ListPlan {
  std::vector<PlannedPose> poses;
};
// `grid`: the Cartesian product of per-axis value lists (first axis slowest).
struct GridPlan {
  struct AxisValues {
    AxisKind axis;
    std::vector<double> values;  // mm or rad
    SourceLocation where;
  };
  std::vector<AxisValues> axes;
};
// `csv`: a file of poses, header naming axis columns (x, y, z, yaw_deg, ...;
// other columns are ignored, at least one axis column is required). Resolved
// relative to the procedure file and read while the procedure is parsed, so
// its errors (file:line, column) come with the procedure's.
struct CsvPlan {
  std::string path;  // as resolved
  std::vector<PlannedPose> poses;
};
// `random`: `count` poses drawn uniformly in the per-axis ranges (clipped to
// the soft limits), seeded; with inside = field_of_view a draw where fewer
// than the required LEDs are visible is rejected and drawn again.
struct RandomPlan {
  enum class Inside { kSoftLimits, kFieldOfView };
  struct Range {
    AxisKind axis;
    double lo, hi;  // mm or rad
    SourceLocation where;
  };
  std::size_t count = 0;
  std::uint64_t seed = 0;
  Inside inside = Inside::kSoftLimits;
  std::vector<Range> ranges;
};

struct PosePlan {
  std::variant<ListPlan, GridPlan, CsvPlan, RandomPlan> kind;
  SourceLocation where;
  // The step's `order: as-written`: visit the poses in the drawn order; by
  // default (`order: shortest`) the engine orders them for the least travel.
  bool as_written = false;
};

// ---- measurements ---------------------------------------------------------

// Statistic that turns per-pose (or per-LED) samples into one measured value.
enum class Statistic { kMax, kMin, kMean, kRms, kP95, kCount };
const char* to_string(Statistic s);

// The metrics the engine computes; a limit names one of them.
// Step kinds a metric can be measured in (bit mask).
enum StepMask : unsigned {
  kInMeasure = 1u << 0,
  kInCalibrate = 1u << 1,
  kInRegister = 1u << 2,
  kInCheck = 1u << 3,
  kInTrack = 1u << 4,
  kInSurvey = 1u << 5,
};
// Every metric, by identity: the engine samples these; their keys, units and
// the step kinds that produce them are in the one catalogue (metric_info),
// which the loader validates a procedure's measurement names against.
enum class Metric {
  kPointError,
  kPointErrorX,
  kPointErrorY,
  kPointErrorZ,
  kPositionError,
  kAttitudeError,
  kPointRepeatability,
  kPositionRepeatability,
  kLedsSeen,
  kImageRms,
  kValidPoses,
  kCalibrationRms,
  kRegistrationRms,
  kDarkLevel,
  kPeakSnr,
  kDynamicPositionError,
  kDynamicAttitudeError,
  kLatency,
  kTrackRejected,
  kTimestampOffset,
  kSurveyRms,
  kLedShift,
  kLedsResurveyed,
  kStageRepeatability,
  kStageRepeatabilityAttitude,
};
inline constexpr std::size_t kMetricCount = 25;
struct MetricInfo {
  Metric id;
  const char* key;         // e.g. "point_error_mm"
  const char* unit;        // e.g. "mm"
  Statistic default_stat;  // how samples reduce when `stat` is not given
  unsigned steps;          // StepMask bits
  const char* description;
};
// The catalogue, for validation and documentation, in Metric order.
std::span<const MetricInfo> metric_catalogue();
const MetricInfo& metric_info(Metric m);
// nullptr when unknown.
const MetricInfo* find_metric(const std::string& key);

// A measurement the step declares. `name` is its key in the file and in the
// record; `metric` the catalogue entry it measures (the same unless the file
// says `metric:`, so one metric can be limited by two statistics).
struct MeasurementSpec {
  std::string name;
  std::string metric;  // catalogue key
  std::string unit;    // from the catalogue (a file may restate it; it must match)
  Statistic stat = Statistic::kMax;
  Limits limits;
  DecisionPolicy decision;
  SourceLocation where;
};

// ---- retry and steps ------------------------------------------------------

enum class OnExhausted { kFail, kError, kAbort, kContinue };
const char* to_string(OnExhausted o);

struct RetryPolicy {
  int limit = 0;  // extra attempts after the first; 0 = no retry
  std::chrono::milliseconds delay{0};
  OnExhausted on_exhausted = OnExhausted::kFail;
  SourceLocation where;
};

// Homing references the axes, then leaves them at the stage's home position.
// kIfNeeded (the default): when every axis already reports referenced and no
// alarm is active, the stage only moves to its home position (a factory
// station homes once after power-on, not once per unit). kAlways: the homing
// routine runs whatever the drives report.
struct HomeStep {
  enum class Reference { kIfNeeded, kAlways };
  std::vector<AxisKind> axes;  // empty = all axes of the stage
  Reference reference = Reference::kIfNeeded;
};
struct LedsStep {
  bool on = false;  // only `off` is allowed today: LEDs are lit by measure steps
};
struct MeasureStep {
  PosePlan poses;
  int repeat = 1;  // passes over the whole plan (repeatability needs >= 2)
  std::vector<MeasurementSpec> measurements;
  bool keep_raw_lines = false;  // journal every captured line as a BLOB
};
enum class CalibrationModel { kPhysical, kDlt7, kLcoef4 };
const char* to_string(CalibrationModel m);
struct CalibrateStep {
  PosePlan poses;
  CalibrationModel model = CalibrationModel::kPhysical;
  std::string output;  // calibration file to write, "" = keep in the run only
  std::vector<MeasurementSpec> measurements;
};
struct RegisterStep {
  PosePlan poses;
  double min_rotation_deg = 30.0;  // rotation diversity the pose set must have
  std::vector<MeasurementSpec> measurements;
};
// `survey`: the ceiling LEDs re-surveyed with the golden sensor (the model's
// sensor) from its readings at the plan's poses, jointly with Y and, with
// solve_mount, X (solver/led_survey.hpp); they replace the model's for the
// rest of the run. `output`: the re-surveyed LEDs as a CSV led,X,Y,Z,u_mm,
// relative to the run's output directory (the same rules as calibrate's).
struct SurveyStep {
  PosePlan poses;
  bool solve_mount = true;
  std::string output;  // "" = keep in the run only
  std::vector<MeasurementSpec> measurements;
};
// A measurement at the current stage position, no motion.
struct CheckStep {
  std::vector<MeasurementSpec> measurements;
};
// `track`: the stage follows a continuous path (its contouring mode) while
// the LEDs flash one per exposure at `flash_rate_hz`; the SCAAT filter
// (solver/tracking.hpp) updates the pose with each flash; every flash's pose
// is compared with the stage's truth at that flash's mid-exposure time.
// Paths are in stage axis space (mm, rad); every path starts and ends at
// rest: its speed ramps up over `ramp_s` (a raised-cosine time scaling)
// and down the same way at its end.
struct TrackPath {
  enum class Kind { kLine, kArc, kLissajous };
  Kind kind = Kind::kLine;
  // line: from -> to (every axis linearly), at speed_mm_s along x, y, z.
  StagePose from, to;
  double speed_mm_s = 50;
  // arc: a circle in x-y about (center_x, center_y) at height z: radius,
  // start angle (from +x, counter-clockwise), turns, speed along the circle;
  // yaw at yaw_rate on top (rad/s), from the start pose's yaw.
  double center_x = 0, center_y = 0, z = 0, radius_mm = 100, start_angle_rad = 0, turns = 1;
  double yaw_start_rad = 0, yaw_rate_rad_s = 0;
  // lissajous: center + amplitude[a] * sin(2 pi frequency[a] t) per axis, for duration_s.
  StagePose center, amplitude, frequency_hz;
  double duration_s = 10;
  double ramp_s = 0.5;
  SourceLocation where;
};
// The filter's settings a track step may change (solver::TrackerOptions;
// unset = the step's defaults).
struct TrackFilter {
  std::optional<bool> constant_velocity;  // `motion: cv` (default ca, constant acceleration)
  std::optional<double> q_accel_mm2_s3, q_jerk_mm2_s5, q_angular_rad2_s3, gate_probability;
  bool refine_leds = false;
};
struct TrackStep {
  TrackPath path;
  TrackFilter filter;
  double flash_rate_hz = 100;
  // Errors are taken from this time after the path's start (the filter
  // acquires and converges first).
  double settle_s = 1.0;
  std::vector<MeasurementSpec> measurements;
};
struct PromptStep {
  std::string text;
  std::string pattern;  // ECMAScript regex the answer must match ("" = any)
  std::string into;     // run field filled: serial, operator, station, or a note key
};
struct WaitStep {
  std::chrono::milliseconds duration{0};
};
struct Step;
struct GroupStep {
  std::vector<Step> steps;
};

struct Step {
  std::string name;  // unique in the procedure; defaults to "<section>[i]"
  std::variant<HomeStep, LedsStep, MeasureStep, CalibrateStep, RegisterStep, CheckStep, TrackStep,
               SurveyStep, PromptStep, WaitStep, GroupStep>
      body;
  std::optional<RetryPolicy> retry;
  std::optional<std::chrono::milliseconds> timeout;
  SourceLocation where;
  // "home", "measure", ... (the step's key in the file).
  const char* kind() const;
};

// ---- the procedure --------------------------------------------------------

struct Requirements {
  std::string sensor = "yps";
  int min_leds = 3;
};

// `qualification:` how the procedure stands to rig qualifications
// (rig/config/qualification_file.hpp; procedures/README.md, "Rig
// qualification"). A procedure that `writes` one establishes it: it measures
// with the rig file's LED survey, never with an earlier qualification, and
// writes the file into the run's output folder only when the run passes.
// Any other procedure measures with the rig's qualification when it has one;
// `missing` says what a rig without one means, `expired` one past its date.
struct QualificationPolicy {
  std::string writes;  // file name in the output folder; "" = writes none
  int valid_days = 0;  // with writes: 1..3650
  enum class Missing { kAccept, kWarn, kRefuse } missing = Missing::kAccept;
  enum class Expired { kRefuse, kWarn } expired = Expired::kRefuse;
};

// Default bound of one pose plan (every kind, before `repeat`), overridden by
// the procedure's top-level `max_poses` (1..kMaxPosesCeiling). A plan over the
// bound is refused before its poses are built (procedures/README.md).
inline constexpr std::size_t kDefaultMaxPoses = 100'000;
inline constexpr std::size_t kMaxPosesCeiling = 10'000'000;

struct Procedure {
  std::string name;
  std::string version;
  std::string description;
  std::string file;  // path as loaded
  Requirements requires_;
  QualificationPolicy qualification;
  std::size_t max_poses = kDefaultMaxPoses;  // per pose plan
  std::vector<Step> setup, main, teardown;
};

}  // namespace ypsrig::rig::procedure

// HardwareExecutor — the measurement path of DESIGN.md, step by step, on the
// hardware interfaces (Stage, LedBank, LinearCcdArray, Clock). Real drivers
// and the sim devices are used the same way; the caller wires them.
//
// One pose of a measure step:
//  1. (planned and checked before the run: pose_plan.hpp)
//  2. move_to, wait until settled; the stage's actual axis positions are the
//     ground truth: T_world_body = Y · K(q_actual) · X (RigModel).
//  3. all LEDs off, capture the dark line set;
//  4. for each LED predicted visible: that LED alone on, capture, the LED
//     off again (on every exit path, errors included), find the line image
//     on every unit (dark subtracted; sub-pixel with a verdict); a check
//     step flashes its LEDs the same way;
//  5. reconstruct each LED in the body frame; solve the pose directly from
//     the image readings;
//  6. compare with the ground truth (point errors, position, attitude);
//  7. commit the pose (every unit's reading of every LED) to the journal in
//     one transaction before the next pose starts.
// Step kinds: home, leds, measure, check, register, calibrate, survey, track
// (rig/src/engine/steps/track.cpp: the sensor in motion, flash by flash).
//
// Pose order (measure, register, calibrate): unless the step says
// `order: as-written`, its poses are visited in the order of the least
// travel time of RigModel::motion (solver/tour.hpp: exact up to
// solver::kExactTourMax poses, else nearest neighbour + 2-opt + Or-opt;
// never slower than the drawn order), starting where the stage was last
// commanded (a home or a run's start: where the stage is). The order is a
// pure function of the plan, that start and the model, so a resumed run
// computes the same one; pose records are indexed by visit position and the
// journal log names the drawn index of each ("order: ..."). Without a motion
// model (RigModel::motion empty) or beyond kMaxOrderedPoses poses the drawn
// order is kept. Every pose step logs its lower bound on station time
// (optimal or spanning-tree travel + settle, plus each pose's captures) and
// reports it with the achieved time to PathOptions::on_step_timing.
//
// calibrate: at every pose of its plan the body-frame LED coordinates come
// from the stage, p_body = (Y · K(q_actual) · X)^-1 · A_world, and every
// unit's reading of every LED is a calibration point; solver::calibrate_sensor
// fits the chosen model from RigModel::nominal_sensor. When the plan has
// rotation diversity (>= kJointMinRotationDeg) X and Y are estimated jointly
// by alternation: calibrate with the current X/Y, solve every pose with the
// calibrated sensor from the same readings, re-fit X/Y (the register fit,
// solver::register_mount_base, prior at the rig file's X/Y), kJointIterations times, calibrating
// last. Without diversity X/Y stay as given (the rig file must then fix them). The calibrated
// sensor, X and Y replace the model's for the rest of the run; its poses join the registration set
// (never used to evaluate accuracy); the result is kept (calibration()) and, with `output`, written
// as a calibration file (relative names: PathOptions::output_dir).
//
// survey: the LEDs re-surveyed with the model's sensor as the golden one
// (solver::resurvey_leds): at every pose of its plan K = the nominal
// kinematics at the actual axis positions and every unit's reading of every
// flashed LED; the prior is the model's LEDs with their survey sigma
// (led_survey_mm, else uncertainty.led_survey_mm, else kSurveyDefaultSigmaMm),
// Y at kSurveyBaseSigmaMm / kSurveyBaseSigmaRad (loose: the LEDs' priors set
// the world frame), X at kSurveyMountSigmaMm / kSurveyMountSigmaRad (held
// when solve_mount is false). A usable fit replaces the model's LEDs, their
// survey sigma (the fit's, per LED: the largest axis), Y and X for the rest
// of the run (registration_covariance: the fit's X/Y block, its correlation
// with the LEDs dropped, so conservative); its poses join the registration
// set; with `output` the LEDs are written as a CSV led,X,Y,Z,u_mm
// (PathOptions::output_dir). LEDs seen from fewer than min_poses_per_led
// poses keep their survey (a WARNING names them; leds_resurveyed counts the
// others). Otherwise unusable: kNotConverged (not converged, a failure) or
// kIllConditioned (converged but no LED re-surveyed, readings that do not fit,
// a non-finite covariance).
//
// register: X (mount) and Y (base) are estimated from the solved sensor poses
// of its plan (>= 3 solved, kIllConditioned otherwise; rotation diversity >=
// min_rotation_deg, kInvalidArgument otherwise) by
// solver::register_mount_base, and replace the model's for the rest of the
// run with the fit's covariance; a fit its summary calls unusable (not
// converged: kNotConverged; directions left unobservable: kIllConditioned)
// ends the step. A later measure step whose plan holds any pose of the
// registration set is refused (kInvalidArgument), so accuracy is always
// evaluated on a disjoint pose set. In a joint calibrate an unusable X/Y fit
// ends the alternation with a WARNING (X and Y as last estimated).
//
// Layout: this file's .cpp holds the measurement path (acquire, replay, the
// pose loop, visit order); each step kind is in rig/src/engine/steps/; the
// LED flash and the per-metric samples in rig/src/engine/executor_support.hpp.
// Metrics are procedure::Metric (the catalogue's one table).
//
// Faults: a retryable capture error (a lost frame, a corrupt streak) is
// retried PathOptions::capture_retries times; everything else ends the step.
// Lifecycle: the devices must be kActive (bring_up() does configure +
// activate). safe_state() works in any state and never throws: all LEDs off,
// then the stage's quick stop, always (not only when a poll says it moves).
// Errors: the device's Result error (its code, device and where), kAborted /
// kTimeout from the step's interruption(). Thread-compatible.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ypsrig/drivers/clock.hpp"
#include "ypsrig/drivers/kinematics.hpp"
#include "ypsrig/drivers/led_bank.hpp"
#include "ypsrig/drivers/linear_ccd_array.hpp"
#include "ypsrig/drivers/rig_state.hpp"
#include "ypsrig/drivers/stage.hpp"
#include "ypsrig/rig/config/calibration_file.hpp"
#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/engine/sequencer.hpp"
#include "ypsrig/rig/procedure/pose_plan.hpp"
#include "ypsrig/solver/calibration.hpp"
#include "ypsrig/solver/line_peaks.hpp"
#include "ypsrig/solver/motion_time.hpp"
#include "ypsrig/solver/pose.hpp"
#include "ypsrig/solver/sensor.hpp"
#include "ypsrig/solver/uncertainty.hpp"

namespace ypsrig::rig::engine {

// What the sequencer knows about the rig (the rig file's content).
struct RigModel {
  solver::Sensor sensor;                    // the model measured with (nominal or calibrated)
  solver::Sensor nominal_sensor;            // start of a calibrate step; no units = `sensor`
  std::vector<solver::Vec3> leds_world_mm;  // index = LedBank index
  solver::Rigid T_flange_body;              // X, mount
  solver::Rigid T_world_base;               // Y, base
  drivers::StageKinematics kinematics;      // nominal unless calibrated
  // The declared uncertainty of the reference (rig file `uncertainty`) and
  // the per-LED survey standard uncertainty (mm; index = LedBank index;
  // shorter = uncertainty.led_survey_mm for the rest).
  UncertaintyDescription uncertainty{};
  std::vector<double> led_survey_mm{};
  // Covariance of the last X/Y fit (register or a joint calibrate), in the
  // right perturbations [X: omega, dt (6); Y: omega, dt (6)], rad and mm;
  // nullopt while X and Y are the rig file's (their uncertainty is then in
  // the rig file's extra terms, if any).
  std::optional<Eigen::Matrix<double, 12, 12>> registration_covariance{};
  // Per unit of `sensor`: its calibrated parameters' covariance (internal
  // units, solver::UnitCalibration::covariance); empty while `sensor` is the
  // rig's nominal one (its error is then in the rig file's extra terms, if any)
  // or a calibration file stores none.
  std::vector<Eigen::MatrixXd> calibration_covariance{};
  // The stage's motion per axis (x, y, z, yaw, pitch, roll: mm, rad; one
  // entry per AxisKind, kAllAxes order) for ordering poses; empty = unknown, the
  // poses stay in their drawn order.
  solver::StageMotion motion;
  // One line set's time beyond its integration (readout), for the lower bound.
  Nanoseconds readout{0};

  solver::Rigid T_world_body(const drivers::StagePose& q) const;

  // What a run on the rig `rig` measures with: the calibration's sensor
  // (else the rig's nominal one; nominal_sensor always the rig's), the LEDs
  // with their survey uncertainty, the declared uncertainty, X and Y (identity
  // when the rig file has none), the stage's motion (rig_factory.hpp) and one
  // line set's `readout` (line_set_readout(), once the devices exist).
  // Precondition: the calibration has as many units as the rig's sensor.
  static RigModel from(const RigDescription& rig,
                       const std::optional<CalibrationFile>& calibration = std::nullopt,
                       Nanoseconds readout = Nanoseconds{0});
};

// The uncertainty of one pose's errors (solver/uncertainty.hpp) on this rig.
// reference_contributions: what the reference T_ref = Y · K(q) · X adds —
// the stage (declared per-axis and angular terms through the kinematics),
// the registration (the X/Y fit's covariance), the rig file's extra terms.
// The pose's image-noise covariance ([omega, dt]; rad, mm): the solve's at
// the assumed sigma_y_mm, rescaled to the residuals' scatter.
solver::Mat6 image_noise_covariance(const RigModel& model, const solver::PoseResult& pose,
                                    double sigma_y_mm);
// LED `led`'s survey standard uncertainty as the budget takes it (mm, per
// axis): led_survey_mm, else uncertainty.led_survey_mm.
double led_survey_sigma_mm(const RigModel& model, std::size_t led);
std::vector<solver::PoseErrorContribution> reference_contributions(const RigModel& model,
                                                                   const drivers::StagePose& q);
// Position and attitude error: the reference's terms, image noise (the
// solve's covariance), the LED survey and the calibration (when the model
// has its covariance). `leds[k]` is the LedBank index of
// `obs[k]`.
solver::PoseErrorUncertainty pose_uncertainty(
    const RigModel& model, const std::vector<solver::PoseErrorContribution>& reference,
    const solver::PoseResult& pose, const std::vector<solver::LedObservation>& obs,
    const std::vector<std::size_t>& leds, double sigma_y_mm);
// Point error of one reconstructed LED, p_body - T_ref^-1 · A (body, mm): the
// reconstruction's image noise, the reference's terms through T_ref^-1, the
// LED's survey and the calibration. p_body: the point reconstructed from
// obs.y_mm with model.sensor (solver::reconstruct, status kOk).
solver::LengthUncertainty point_uncertainty(
    const RigModel& model, const std::vector<solver::PoseErrorContribution>& reference,
    const solver::Rigid& T_ref, const solver::LedObservation& obs, const solver::Vec3& p_body,
    std::size_t led, double sigma_y_mm);

struct Devices {
  drivers::Stage& stage;
  drivers::LedBank& leds;
  drivers::LinearCcdArray& ccd;
  drivers::Clock& clock;
};

// Station time of one attempt of a pose step (measure, register, calibrate),
// seconds of the rig's clock. lower_bound_s = travel_bound_s + capture_s: the
// optimal (or spanning-tree) travel + settle time of the step's poses from
// its start, plus each pose's line sets (dark + every predicted LED, at
// integration + readout). achieved_s: the step's poses, first move to last
// commit (NaN when poses were replayed from a journal: not comparable).
struct StepTiming {
  std::string step;
  int attempt = 0;
  std::size_t poses = 0;                            // visits (plan poses × repeats)
  bool ordered = false;                             // reordered for travel time (false: as written)
  double drawn_travel_s = 0, planned_travel_s = 0;  // in drawn / in visit order
  double travel_bound_s = 0, capture_s = 0, lower_bound_s = 0;
  double achieved_s = 0;
};

// Poses of a step beyond which the order stays as drawn (the travel matrix
// is quadratic in memory and the local search in time).
inline constexpr std::size_t kMaxOrderedPoses = 500;

struct PathOptions {
  Nanoseconds settle_timeout = std::chrono::seconds(30);
  Nanoseconds home_timeout = std::chrono::seconds(120);
  Nanoseconds capture_timeout = std::chrono::seconds(1);
  // Extra attempts after a retryable capture error (a lost frame, a corrupt
  // streak); non-retryable errors (disconnect) are never retried.
  int capture_retries = 1;
  solver::PeakOptions peaks;
  std::string output_dir;  // relative calibrate outputs go here ("" = current directory)
  std::string source;      // provenance written into calibration files, e.g. "journal.db run 3"
  // Called at the end of every pose step attempt (same thread as execute()).
  std::function<void(const StepTiming&)> on_step_timing;
};

// The result of the last calibrate step of a run.
struct CalibrationOutcome {
  std::string step;
  solver::SensorCalibration calibration;
  solver::Rigid T_flange_body, T_world_base;  // X and Y used by the final fit
  bool joint = false;                         // X/Y estimated jointly
  int iterations = 0;
  std::string written;  // the calibration file, "" when not written
};

// The survey step's priors (measurement_path.hpp, "survey").
inline constexpr double kSurveyDefaultSigmaMm = 1.0;  // an LED without a declared survey sigma
inline constexpr double kSurveyBaseSigmaMm = 50.0, kSurveyBaseSigmaRad = 0.05;
inline constexpr double kSurveyMountSigmaMm = 5.0, kSurveyMountSigmaRad = 0.01;

inline constexpr int kJointIterations = 4;
inline constexpr double kJointMinRotationDeg = 30.0;

class HardwareExecutor final : public StepExecutor {
 public:
  HardwareExecutor(Devices devices, RigModel model, PathOptions options = {});

  // configure() + activate() every device that is not active yet.
  Result<void> bring_up();
  // Soft limits and the field-of-view predictor for check_against_rig.
  procedure::StageEnvelope envelope() const;

  // Runs the step, then logs every fault a device recovered from meanwhile
  // (Device::take_recovered_faults) as a WARNING of the step.
  Result<std::vector<double>> execute(StepContext& ctx) override;
  void safe_state() noexcept override;

  const RigModel& model() const { return model_; }
  const std::optional<CalibrationOutcome>& calibration() const { return calibration_; }

  // Resume: poses an earlier run of the same procedure journaled, by (step
  // name, attempt), each in index order. A pose found here is not measured
  // again: its journaled axis positions and every unit's readings are used as
  // if just acquired (and committed to the current run), so registration,
  // calibration and every statistic are rebuilt from the journal and the
  // stage only moves for the poses that follow.
  //
  // Exact resume: with set_rig_state(), every pose measured here is
  // committed with the rig's state token taken right after its last capture
  // (PoseRecord::rig_state), and after the LAST replayed pose of each step
  // attempt that token is given back to the rig before any device is touched
  // again — so the rig continues as it was when that pose was committed and,
  // with the same seeds, the run ends exactly as an uninterrupted one.
  // Steps without poses (home, check, ...) run again; they run on the same
  // state as in the earlier run (the state at the start for those before
  // the first pose, a restored one after it). A replayed pose without a
  // token (a rig without snapshots, an older journal) is used as is and the
  // rig stays as it is (restore_skipped() counts them). A token the rig
  // refuses ends the step ERROR.
  using ReplayPoses = std::map<std::pair<std::string, int>, std::vector<journal::PoseRecord>>;
  void set_replay(ReplayPoses poses) { replay_ = std::move(poses); }
  std::int64_t replayed_poses() const { return replayed_; }
  // The rig's state snapshots (rig_factory: sim rigs only); null = none.
  void set_rig_state(drivers::RigStateSnapshots* state) { state_ = state; }
  std::int64_t restored_states() const { return restored_; }
  std::int64_t restore_skipped() const { return restore_skipped_; }

 private:
  Result<std::vector<double>> execute_step(StepContext& ctx);
  struct Samples;
  struct Acquired {
    drivers::StagePose actual;
    solver::Rigid T_model;  // Y · K(actual) · X of the current model
    journal::PoseRecord record;
    std::vector<solver::LedObservation> obs;
    std::vector<std::size_t> leds;  // LED index of each obs
    std::vector<bool> complete;     // every unit read it
    int seen = 0;
    bool replayed = false;  // from the journal (record.rig_state is the journaled token)
  };
  // `moving`: the move to `target` was already started (start_next_move);
  // acquire waits for it to settle instead of commanding it.
  Result<Acquired> acquire(StepContext& ctx, const drivers::StagePose& target, bool keep_raw,
                           bool moving = false);
  // The journaled pose `index` of this step attempt if set_replay() has it,
  // else acquire().
  Result<Acquired> acquire_or_replay(StepContext& ctx, const drivers::StagePose& target,
                                     bool keep_raw, std::int64_t index, bool moving = false);
  // The visit order of a pose step (positions -> plan indices) and its bound.
  struct Visits {
    std::vector<std::size_t> order;
    StepTiming timing;
    Nanoseconds started{0};
    std::int64_t replayed_before = 0;
  };
  Result<Visits> plan_visits(StepContext& ctx, const std::vector<procedure::PlannedPose>& plan,
                             bool as_written, int repeat);
  // The achieved time into `v`, logged and handed to on_step_timing.
  void finish_visits(Visits& v);
  // Before a pose is committed: the rig's state token into its record.
  Result<void> keep_state(Acquired& a);
  // One visit of a pose step: the plan pose, the visit's position over all
  // repeats (the pose record's index) and the repeat (0-based); the solved
  // pose's errors, when the step evaluates them, for the progress display.
  struct PoseVisit {
    std::size_t plan_index = 0;
    std::int64_t index = 0;
    int repeat = 0;
    std::optional<double> position_error_mm{}, attitude_error_deg{};
  };
  using AtPose = std::function<Result<void>(Acquired&, PoseVisit&)>;
  // The pose loop of measure, register and calibrate: plans the visit order
  // (plan_visits), then for each visit of `repeat` passes — skipping those
  // before ctx.first_pose — checks for an interruption, acquires (or
  // replays) the pose, lets `at_pose` evaluate it and fill its record,
  // commits the record with the rig's state and reports progress (with the
  // errors `at_pose` left in the visit); then the step's timing
  // (finish_visits). The first error ends the loop (the stage may then be on
  // its way to the next pose: the executor's safe state stops it). Activities: kMoving
  // (acquire), kCapturingDark, kFlashing per LED, kSolving before `at_pose`.
  // Overlap: once a pose's lines are in (LEDs off) and its rig state kept,
  // the move to the step's next pose starts; the solve and the journal
  // commit run while the stage travels. A replayed pose starts no move.
  Result<void> visit_poses(StepContext& ctx, const std::vector<procedure::PlannedPose>& plan,
                           bool as_written, int repeat, bool keep_raw, const AtPose& at_pose);
  // One file per step kind: rig/src/engine/steps/<kind>.cpp.
  Result<std::vector<double>> register_xy(StepContext& ctx, const procedure::RegisterStep& r);
  Result<std::vector<double>> measure(StepContext& ctx, const procedure::MeasureStep& m);
  Result<std::vector<double>> calibrate(StepContext& ctx, const procedure::CalibrateStep& c);
  Result<std::vector<double>> check(StepContext& ctx, const procedure::CheckStep& c);
  Result<std::vector<double>> track(StepContext& ctx, const procedure::TrackStep& t);
  Result<std::vector<double>> survey(StepContext& ctx, const procedure::SurveyStep& v);
  Result<void> home(StepContext& ctx, const procedure::HomeStep& h);
  Result<void> leds(StepContext& ctx, const procedure::LedsStep& l);
  // After safe_state()'s stop the axes may still be decelerating, and a drive
  // refuses a new command until they rest: the next home or move waits.
  Result<void> rest_after_stop(StepContext& ctx);

  Devices dev_;
  bool stop_sent_ = false;  // by safe_state(), since the last home or move
  RigModel model_;
  PathOptions opt_;
  std::vector<drivers::StagePose> registered_;  // the registration set
  // Where the stage was last sent (a pose, measured or replayed); unset after
  // a home and at the start: the stage is asked.
  std::optional<drivers::StagePose> last_target_;
  std::optional<CalibrationOutcome> calibration_;
  ReplayPoses replay_;
  std::int64_t replayed_ = 0;
  drivers::RigStateSnapshots* state_ = nullptr;
  std::int64_t restored_ = 0, restore_skipped_ = 0;
};

}  // namespace ypsrig::rig::engine

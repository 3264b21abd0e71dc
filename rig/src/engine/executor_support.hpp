// What the HardwareExecutor's step files share (internal to rig/src/engine):
// the per-metric samples of a step attempt, the dark set, and the one
// flash-and-find of an LED that acquire() and check() both use.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ypsrig/rig/engine/measurement_path.hpp"
#include "ypsrig/rig/engine/statistics.hpp"
#include "ypsrig/rig/journal/run_models.hpp"
#include "ypsrig/rig/procedure/procedure.hpp"
#include "ypsrig/solver/line_peaks.hpp"
#include "ypsrig/solver/uncertainty.hpp"

namespace ypsrig::rig::engine {

namespace detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Stage polls while settling; a stop request is seen within one period.
inline constexpr drivers::Nanoseconds kSettlePoll = std::chrono::milliseconds(10);

using journal::pose_values;  // w >= 0 (journal/run_models.hpp)
// The step's name as the error's `where` when the device left it empty.
Error with_step(Error e, const std::string& step);

// One line set; a retryable capture error (no frame in time, a streak of
// corrupt frames) is retried up to opt.capture_retries times with the LEDs as
// they are, so one lost frame does not end a run. A disconnect is not
// retryable and ends the step at once.
Result<drivers::LineSet> capture_set(drivers::LinearCcdArray& ccd, const PathOptions& opt);

// All LEDs off, one line set, and each line's dark reference
// (solver::prepare_dark_line), index = unit. Activity: kCapturingDark.
struct DarkSet {
  drivers::LineSet set;
  std::vector<std::vector<std::int32_t>> dark;
};
Result<DarkSet> capture_dark(const StepContext& ctx, const Devices& dev, const PathOptions& opt);

// Owns an LED once set_only() accepted it: off() turns it off and reports the
// bank's error; if the owner leaves without off() (an error, an exception),
// the destructor turns it off (best effort: the step already has its error).
class LitLed {
 public:
  explicit LitLed(drivers::LedBank& leds) : leds_(leds) {}
  LitLed(const LitLed&) = delete;
  LitLed& operator=(const LitLed&) = delete;
  ~LitLed();
  Result<void> light(std::size_t led);
  Result<void> off();

 private:
  drivers::LedBank& leds_;
  bool lit_ = false;
};

// All LEDs off and one line set, the dark references not yet prepared
// (prepare_dark(), e.g. while the first LED's set is captured).
Result<drivers::LineSet> capture_dark_set(const StepContext& ctx, const Devices& dev,
                                          const PathOptions& opt);
Result<DarkSet> prepare_dark(drivers::LineSet set, const solver::CcdGeometry& ccd);

// One LED's line images: LED `led` alone on, one line set, the LED off again
// (on every exit path), then the line image found on the first `units` lines
// against `dark` (fewer when the set or the dark set has fewer lines).
// Errors: the LED bank's (set_only, all_off; all_off first), the capture's,
// the peak finder's (a wrong line length). Activity: kFlashing with `led`.
struct Flash {
  drivers::LineSet set;
  std::vector<solver::PeakResult> peaks;  // index = unit
  bool complete = true;                   // every unit found it (PeakStatus::kOk)
};
Result<Flash> flash_and_find(const StepContext& ctx, const Devices& dev, const PathOptions& opt,
                             std::size_t led, const DarkSet& dark, std::size_t units,
                             solver::LineScratch& scratch);

// One LED lit alone and its line set begun (LinearCcdArray::begin_capture),
// so that the caller searches the previous LED's lines while the board
// integrates and reads out this one's. finish() ends the set and turns the
// LED off; a retryable error of the begin or the finish is retried as
// capture_set does, with the LED still on. If the owner
// leaves with a set begun (an error, an exception), the destructor finishes
// it, drops it, and turns the LED off (best effort, as LitLed).
class LitCapture {
 public:
  LitCapture(const Devices& dev, const PathOptions& opt) : dev_(dev), opt_(opt), lit_(dev.leds) {}
  LitCapture(const LitCapture&) = delete;
  LitCapture& operator=(const LitCapture&) = delete;
  ~LitCapture();
  // Activity kFlashing with `led`. Errors: the LED bank's, the begin's when
  // it is not retryable (the LED is then off again). kState when begun.
  Result<void> begin(const StepContext& ctx, std::size_t led);
  Result<drivers::LineSet> finish();
  bool begun() const { return begun_; }

 private:
  const Devices& dev_;
  const PathOptions& opt_;
  LitLed lit_;
  bool begun_ = false;
  std::optional<Error> begin_error_;  // retryable: finish() retries it
};

// The line image of `set`'s first `units` lines against `dark` (fewer when
// the set or the dark set has fewer lines). Errors: the peak finder's (a
// wrong line length).
Result<Flash> find_lines(drivers::LineSet set, const Devices& dev, const PathOptions& opt,
                         const DarkSet& dark, std::size_t units, solver::LineScratch& scratch);

}  // namespace detail

// Per-metric statistics of one step attempt, streamed (bounded memory).
struct HardwareExecutor::Samples {
  std::map<procedure::Metric, StreamingStat> by_metric;
  // A sample's uncertainty (accuracy metrics).
  std::map<procedure::Metric, solver::StatisticUncertainty> u_by_metric;
  // Repeatability (repeat >= 2 only): per plan pose, a running mean and sum
  // of squared deviations (Welford) of each LED's body point and of the
  // solved position over the repeats.
  struct Spread {
    int n = 0;
    solver::Vec3 mean = solver::Vec3::Zero();
    double m2 = 0;
    void add(const solver::Vec3& p) {
      ++n;
      const solver::Vec3 d = p - mean;
      mean += d / double(n);
      m2 += d.dot(p - mean);
    }
    double rms() const { return std::sqrt(m2 / double(n)); }
  };
  std::map<std::pair<std::size_t, int>, Spread> led_points;
  std::map<std::size_t, Spread> positions;
  // The errors' scatter over the repeats and the image noise the solver's
  // covariance gives them (mm^2, rad^2): the stage's repeatability.
  struct ErrorScatter {
    Spread position, attitude;
    double position_noise = 0, attitude_noise = 0;  // sums of covariance traces
  };
  std::map<std::size_t, ErrorScatter> errors;

  void add(procedure::Metric m, double v) { by_metric[m].add(v); }
  void add(procedure::Metric m, double v, const solver::LengthUncertainty& u) {
    add(m, v);
    u_by_metric[m].add(v, u);
  }
  void finish_repeatability();
  // One value (or uncertainty) per declared measurement, in order: its
  // metric's samples reduced by its statistic.
  std::vector<double> values(const std::vector<procedure::MeasurementSpec>& specs) const;
  std::vector<std::optional<solver::LengthUncertainty>> uncertainties(
      const std::vector<procedure::MeasurementSpec>& specs) const;
};

}  // namespace ypsrig::rig::engine

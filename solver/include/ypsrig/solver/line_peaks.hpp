// Line processing: a raw TCD1304 line -> the sub-pixel position of its line
// image, with a quality verdict; the Cramér–Rao bound of that position; the
// exposure that brings a peak to a target level.
//
// Signal domain: "signal" is ADU above the per-line dark reference (the mean
// of the optically shielded elements), positive with light:
//   signal[j] = mean(raw[shielded]) - raw[leading + j] - dark[j]
// where dark is an optional dark line (LEDs off) prepared by
// prepare_dark_line. Pixel j has its centre at u = j (SENSOR_MODEL.md).
//
// Methods (PeakMethod), all on a window around the brightest pixel:
//   kCentroid      first moment of the background-subtracted signal over the
//                  image's support (background from the flanks);
//   kGaussianFit   Gauss–Newton fit of A·exp(-(j-u)²/2s²) + b;
//   kMatchedFilter (default) correlation with a template matched to the line:
//                  a box of the measured width convolved with a Gaussian of
//                  the measured edge sharpness (a Gaussian for narrow lines),
//                  pixel-integrated; the correlation peak is found by Newton
//                  iterations on its derivative (~5 µs a line). With
//                  PeakOptions::profile_fit, or a told smear_px != 0, that
//                  start is then refined by a weighted least-squares fit of the template's family
//                  box(w) * box(l) * Gaussian(s) (a trapezoid with Gaussian
//                  edges; l starts at the told smear_px) with position,
//                  amplitude, background and shape free, each pixel weighted
//                  by its shot + background noise (gain_e_per_adu): the
//                  maximum-likelihood position for a line of that family,
//                  within 1.05x the Cramér–Rao bound of the renderer's shapes,
//                  static (every emitter width, defocus and SNR 20..200 of
//                  tests/unit/lines) and smeared up to kMaxSmearPx. Cost:
//                  ~130 µs per static line, ~330 µs smeared by 20 px (the
//                  fit's erf calls; bench/bench_lines.cpp, 2.4 GHz core)
//                  against ~5 µs for kCentroid. See tests/unit/lines/ for the
//                  measurements behind the choice.
//
// Verdicts (PeakStatus), in order of precedence: kNone (nothing above
// detect_snr), kClipped (the image runs off a CCD end), kSaturated (>= 2
// pixels at the saturation level), kTooWide (FWHM > max_width_px),
// kMultiple (another peak outside the chosen one's support, at least
// second_peak_fraction of its amplitude and above detect_snr), kTooDim
// (SNR < min_snr), kSmeared (the told |smear_px| > max_smear_px: the line
// moved too far during the exposure to trust its position), kOk. With
// several peaks the brightest is chosen: a reflection has lost light at the
// reflecting surface and is blurred, so the direct image is the brightest; a
// second lit LED is a procedure fault that the status reports either way. u
// is computed for every status but kNone.
//
// Hot path: process_line / find_peak do not allocate (the caller owns a
// LineScratch); thread safety: pure functions, one scratch per thread.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/solver/line_render.hpp"
#include "ypsrig/solver/unit_model.hpp"

namespace ypsrig::solver {

enum class PeakMethod { kCentroid, kGaussianFit, kMatchedFilter };
const char* to_string(PeakMethod m);

enum class PeakStatus { kOk, kNone, kTooDim, kSaturated, kMultiple, kTooWide, kClipped, kSmeared };
// "ok", "none", "too_dim", "saturated", "multiple", "too_wide", "clipped",
// "smeared".
const char* to_string(PeakStatus s);

// The longest smear (px) at which kMatchedFilter is validated within 1.05x
// the smeared shape's Cramér–Rao bound at peak SNR >= 20 (told the smear;
// told 0, its free trapezoid takes up a smear to the same length on the
// tests' shapes). Beyond it, at peak SNR 20 a long flat line's fit has
// outliers (1.1-1.4x at 40 px).
inline constexpr double kMaxSmearPx = 20.0;

struct PeakOptions {
  PeakMethod method = PeakMethod::kMatchedFilter;
  double detect_snr = 6.0;  // peak amplitude / background noise below this: kNone
  double min_snr = 20.0;    // below this: kTooDim
  // Signal (ADU above the dark reference) at or above which find_peak counts
  // a pixel as saturated.
  double saturation_adu = 38800;
  // Raw count at or below which process_line counts an element as saturated
  // (it then uses dark reference - saturation_raw_adu as saturation_adu, so
  // the dark signal of long exposures does not hide saturation). Default:
  // Tcd1304Electronics' dark level less 97 % of its 40000-ADU swing. < 0: off.
  double saturation_raw_adu = 60000 - 38800;
  double max_width_px = 60.0;         // FWHM above this: kTooWide
  double second_peak_fraction = 0.1;  // of the chosen peak's amplitude
  int edge_margin_px = 1;             // support within this of a CCD end: kClipped
  // Expected exposure smear, px (centre at the end of the exposure - at its
  // start; the sign does not matter): the caller knows the stage velocity.
  // kMatchedFilter's profile fit convolves its template with a box of this
  // width. Told 0 on a smeared line, the fit's free width absorbs the smear
  // (see kMaxSmearPx).
  double smear_px = 0;
  // kMatchedFilter: refine by the weighted profile fit even when smear_px is
  // 0 (within 1.05x the Cramér–Rao bound on every static shape of
  // tests/unit/lines, against up to 1.17x without; ~25x the cost). Off by
  // default: the rig's capture path keeps the fast filter (issue 19's
  // throughput); a told smear turns the fit on by itself.
  bool profile_fit = false;
  // |smear_px| above this: kSmeared. Default kMaxSmearPx, the longest smear
  // at which the precision is validated.
  double max_smear_px = kMaxSmearPx;
  // Electrons per ADU (Tcd1304Electronics::gain_e_per_adu): the profile fit
  // weights each pixel by 1 / (noise² + signal / gain), its shot noise.
  // 0: equal weights (white noise).
  double gain_e_per_adu = 0.6;
};

struct PeakResult {
  double u_px = std::numeric_limits<double>::quiet_NaN();
  double width_px = 0;    // full width at half maximum
  double amplitude = 0;   // ADU above the local background (fitted for kGaussianFit)
  double background = 0;  // local background, ADU above the dark reference
  double noise = 0;       // background noise estimate, ADU rms
  double snr = 0;         // amplitude / noise
  PeakStatus status = PeakStatus::kNone;
  int n_candidates = 0;                                           // separate peaks seen on the line
  double second_u_px = std::numeric_limits<double>::quiet_NaN();  // brightest other peak
  double second_amplitude = 0;
};

// Reusable per-thread buffers for one CCD layout.
struct LineScratch {
  explicit LineScratch(const CcdGeometry& ccd);
  std::vector<float> signal;       // effective pixels, after process_line
  std::vector<std::int32_t> work;  // integer signal and block padding (internal)
};

// A dark line (LEDs off) in the signal domain, rounded to whole ADU: the
// per-pixel offset that process_line subtracts. Several lines may be averaged
// by the caller before. Errors: wrong raw length.
Result<std::vector<std::int32_t>> prepare_dark_line(std::span<const std::uint16_t> raw,
                                                    const CcdGeometry& ccd);

// raw (ccd.raw_elements) -> signal (ccd.effective_pixels); dark may be empty.
// Returns the dark reference (mean raw count of the shielded elements).
// Errors: wrong raw or dark length.
Result<float> raw_to_signal(std::span<const std::uint16_t> raw, const CcdGeometry& ccd,
                            std::span<const std::int32_t> dark, std::span<float> signal);

// Finds the line image on a signal line (any length >= 64).
PeakResult find_peak(std::span<const float> signal, const PeakOptions& options);

// raw_to_signal + find_peak.
Result<PeakResult> process_line(std::span<const std::uint16_t> raw, const CcdGeometry& ccd,
                                std::span<const std::int32_t> dark, const PeakOptions& options,
                                LineScratch& scratch);

// Cramér–Rao bound on u (px, standard deviation) for a line image of known
// shape (smeared too: LineImage::smear_px, the derivative taken of the
// smeared profile) with unknown position, amplitude and background, under the renderer's
// noise (shot noise of light, ambient and dark signal, read noise,
// quantisation; Gaussian approximation). The dark reference's noise is a
// common offset absorbed by the background.
double position_crb_px(const LineImage& image, const CcdGeometry& ccd,
                       const RenderConditions& conditions, const Tcd1304Electronics& electronics);

// The same from an expected light profile (e⁻ per effective pixel, without
// background), its derivative in u, the background (e⁻ per pixel, ambient
// plus dark signal) and the electronics.
double position_crb_px(std::span<const double> light_e, std::span<const double> dlight_du_e,
                       double background_e, const Tcd1304Electronics& electronics);

// Exposure from one trial line: the integration time that brings the peak
// (amplitude plus background) to target_fraction of full_scale_adu, assuming
// signal proportional to time, clamped to [min_s, max_s].
struct ExposureAdvice {
  double integration_s = 0;
  // False when the trial could not be measured linearly (saturated: the
  // result is a cautious reduction; no peak: a cautious increase); retake.
  bool from_measurement = false;
};
struct ExposureOptions {
  double target_fraction = 0.6;
  double full_scale_adu = 40000;  // Tcd1304Electronics::saturation_adu()
  double min_s = 10e-6;           // TCD1304 minimum
  double max_s = 1.0;
  double step_when_unmeasurable = 4.0;  // factor when saturated or no peak
};
ExposureAdvice suggest_integration(const PeakResult& trial, double trial_integration_s,
                                   const ExposureOptions& options = {});

}  // namespace ypsrig::solver

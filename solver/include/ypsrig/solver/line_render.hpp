// The optical renderer: the raw TCD1304 line one imaging unit sees when
// emitters (LEDs) are lit in front of it. The simulators draw with it; the
// line-processing tests measure against it. It depends on the sensor model
// only (no driver).
//
// Geometry (SENSOR_MODEL.md): an emitter's body-frame position projects
// through UnitModel::project_mm and CcdGeometry::u_from_y to the centre u of
// its line image. The line profile is the convolution of
//   - the emitter's image: a uniform disc of diameter s imaged at s·f/D
//     (f lens-to-CCD, D object depth along the unit's optical axis), whose
//     projection on the CCD axis is a semi-ellipse;
//   - the defocus blur: a box of width A·|1 - f/F + f/D| where A is the lens
//     aperture width along the measuring direction and F the focal length
//     that focuses LensOptics::focus_distance_mm at f (F = f·Df/(f + Df));
//   - a Gaussian point spread (aberrations, diffraction, charge diffusion);
//   - the exposure smear: a box of width |LineImage::smear_px| when the image
//     moves along the CCD during the integration (constant rate; see
//     LineEmitter::v_body_mm_per_s);
//   - the pixel aperture (100 % fill factor, 1 px box).
// It is evaluated in closed form (the Gaussian's CDF and its antiderivative,
// from a table of their Taylor coefficients: within 3e-14 of erf) over a
// Gauss–Chebyshev quadrature of the semi-ellipse, so expected values are
// exact to ~1e-6 of the signal. The
// smear is integrated analytically too (the second antiderivative of the
// Gaussian's CDF at the corners of the two boxes), not by sub-steps, so a
// smeared image's centroid is exactly the mean of its start and end centres
// and its second central moment exactly the static one plus smear²/12 (up to
// the pixel-sampling alias, ~exp(-2 pi² sigma²) = 3e-9 at sigma = 1 px). A
// smear below kMinSmearPx is drawn static: the static path is unchanged.
//
// Photometry: LineEmitter::intensity_e_per_s is the number of photoelectrons
// per second that the emitter's whole line image collects on a unit at 1 m
// distance, on axis. It scales as (1 m / r)² · cos(obliquity), r the
// distance from the lens principal point and obliquity the angle between the
// line of sight and the optical axis e_z.
//
// ADC mapping (documented design of a plausible 16-bit TCD1304 board): the CCD
// output sits near 2.5 V for no light and falls with light. The board maps it
// so that an unexposed pixel reads dark_level_adu (60000) and every electron
// lowers the count by 1/gain_e_per_adu (0.6 e⁻/ADU); the CCD saturates at
// full_well_e = 24000 e⁻, 40000 ADU below the dark level (the ≈ 600 mV swing
// at 15 µV/ADU). Counts are rounded and clipped to [0, 2^adc_bits - 1].
//   raw = clip(round(dark_level_adu - (e_signal + e_read) / gain_e_per_adu))
// Elements of a raw line (CcdGeometry): effective pixels carry light, ambient
// and dark signal; the optically shielded elements (16..27) carry the dark
// signal only; the other dummy elements carry read noise only.
//
// Noise: photon and dark-signal shot noise (Poisson), read noise (Gaussian,
// e⁻ rms), optional fixed pattern (PRNU on light, DSNU on dark signal) drawn
// from its own seed (it belongs to the chip, not to the frame; fixed_pattern()
// computes it once per chip), quantisation, saturation, optional
// non-linearity. A pixel's shot + read noise is drawn as ONE Gaussian
// N(m, m + r²) (m expected electrons, r read noise) where that sum is Gaussian
// to within kMaxNoiseSkewness (its skewness m / (m + r²)^1.5; at r = 60 e⁻ it
// never exceeds 0.0064, so every unclipped pixel takes this path) and where the
// signal cannot reach full well (m + kClipMarginSigmas·√m < full well). Elsewhere
// (near full well, non-linearity > 0, small read noise) the exact path draws
// the signal alone (Poisson; a Gaussian where the Poisson's own skewness 1/√m
// is within the same bound), clips it at full well, compresses it and adds the
// read noise. Each line draws one value from the caller's rng to seed its own
// noise stream (splitmix64, one word of state); Gaussians come from a
// 256-layer Marsaglia–Tsang ziggurat on it (exact distribution; ~99 % of the
// samples one 64-bit draw and a compare), ~2.5x fewer instructions per pixel
// than Boost.Random's ziggurat on taus88 (bench/bench_lines.cpp, callgrind).
//
// Determinism: for the same inputs and the same rng state the output is
// bit-identical, and the caller's rng advances by exactly one draw per line.
// Thread safety: pure functions; the rng is the caller's.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include "ypsrig/foundation/result.hpp"
#include "ypsrig/solver/unit_model.hpp"

namespace ypsrig::solver {

// Electrical characteristics of a TCD1304 and its capture board.
struct Tcd1304Electronics {
  int adc_bits = 16;                     // 8..16
  double dark_level_adu = 60000;         // count of an unexposed pixel (≈ 2.5 V)
  double gain_e_per_adu = 0.6;           // electrons per count (HARDWARE.md)
  double full_well_e = 24000;            // saturation, ≈ 600 mV swing (40000 ADU)
  double read_noise_e = 60;              // rms (HARDWARE.md, 16-bit board)
  double dark_current_e_per_s = 8000;    // ≈ 2 mV at 10 ms = 80 e⁻ (HARDWARE.md)
  double prnu_rms = 0;                   // photo-response non-uniformity, relative rms
  double dsnu_rms = 0;                   // dark-signal non-uniformity, relative rms
  std::uint64_t fixed_pattern_seed = 1;  // the chip's fixed pattern (PRNU/DSNU)
  double nonlinearity = 0;               // fractional compression at full well (< 0.002)

  // Signal (ADU above the dark reference) at which the CCD saturates.
  double saturation_adu() const { return full_well_e / gain_e_per_adu; }
  int adc_max() const { return (1 << adc_bits) - 1; }
};

// The unit's lens as the renderer needs it (not part of the geometric model).
struct LensOptics {
  double focus_distance_mm = 2000;  // object depth in sharp focus at the unit's f
  double aperture_mm = 4.0;         // lens aperture width along the measuring direction
  double psf_sigma_px = 1.0;        // Gaussian point spread, pixels (> 0)
  // Lens-to-CCD distance f. Default: the physical unit's f, an lcoef4's f, or
  // -1/L7 of a dlt7.
  std::optional<double> image_distance_mm;
};

// One light source in front of the sensor.
struct LineEmitter {
  Vec3 p_body_mm = Vec3::Zero();   // at mid-exposure
  double intensity_e_per_s = 5e7;  // e⁻/s of the whole line image at 1 m on axis
  double diameter_mm = 5.0;        // emitting disc (an LED's lens or diffuser)
  // Velocity of the emitter relative to the sensor, body frame (the sensor's
  // motion seen from the sensor), during the exposure. Zero: a static image.
  Vec3 v_body_mm_per_s = Vec3::Zero();
};

// A stray reflection (lens barrel, window): a dimmer, blurred copy of each
// emitter's image, displaced along the CCD.
struct Reflection {
  double fraction = 0.2;        // electrons of the ghost / electrons of the direct image
  double shift_px = 60;         // ghost centre - direct centre, pixels
  double extra_sigma_px = 3.0;  // additional Gaussian blur of the ghost, pixels
};

// One exposure.
struct RenderConditions {
  double integration_s = 0.01;        // >= 10 µs (TCD1304 minimum)
  double ambient_e_per_px_per_s = 0;  // uniform background light on effective pixels
  LensOptics optics;
  std::optional<Reflection> stray;
};

// The noise-free line image of one emitter on one unit (pixels).
struct LineImage {
  // Centre (SENSOR_MODEL.md pixel coordinate); with smear, the mean of the
  // centres at the start and the end of the exposure (= the centroid).
  double u_px = 0;
  double electrons = 0;         // total over the whole image, before PRNU
  double emitter_width_px = 0;  // diameter of the emitter's image s·f/D
  double blur_px = 0;           // defocus box width
  double psf_sigma_px = 1.0;    // Gaussian point spread
  // Exposure smear: centre at the end of the exposure - centre at its start
  // (px; the centre moves at a constant rate in between). The profile is the
  // static one convolved with a box of width |smear_px|.
  double smear_px = 0;
};

// A smear shorter than this (px) is drawn static: its second moment
// smear²/12 < 1e-7 px², and the two-box closed form would lose digits to
// cancellation (its terms are divided by blur·smear).
inline constexpr double kMinSmearPx = 1e-3;

// Checks the domain of the inputs (integration >= 10 µs, positive widths and
// gains, ADC bits 8..16, dark level inside the ADC range, ...).
Result<void> validate_render_inputs(const CcdGeometry& ccd, const RenderConditions& conditions,
                                    const Tcd1304Electronics& electronics);

// The line image of one emitter; nullopt when it is behind the lens (at
// mid-exposure or at either end of a moving emitter's exposure). The image
// may lie partly or wholly off the CCD. A moving emitter (v_body_mm_per_s)
// is projected at the start and the end of the exposure, p ∓ v·T/2: u_px is
// the mean of the two centres and smear_px their difference (the image is
// taken to move at a constant rate between them: the projection's curvature,
// ~u''·(vT)²/8, is neglected); width, blur and electrons are those at
// mid-exposure (no change of brightness during the exposure).
std::optional<LineImage> line_image(const UnitModel& unit, const CcdGeometry& ccd,
                                    const LineEmitter& emitter, const RenderConditions& conditions);

// Adds the expected electrons of image to e_per_px (one value per effective
// pixel, size ccd.effective_pixels).
void add_line_profile_e(const LineImage& image, std::span<double> e_per_px);

// A Gaussian stands in for shot + read noise only where the sum's skewness is
// at most this. The Edgeworth correction of the CDF, -phi(x)(x² - 1)·γ/6, is
// then below 0.067·γ = 7e-4 anywhere: under the resolution of a Kolmogorov
// test on 10⁶ samples (≈ 1.4e-3 at 5 %), and no peak finder sees third moments.
inline constexpr double kMaxNoiseSkewness = 0.01;
// The single-Gaussian path needs the signal to stay below full well (it is
// clipped before the read noise is added): mean + 6 shot sigmas, so a clip is
// missed with probability < 1e-9 per pixel.
inline constexpr double kClipMarginSigmas = 6.0;

// The chip's fixed pattern, per effective pixel: the light gain (PRNU) and the
// dark-signal factor (DSNU), each >= 0; an empty vector means "all 1" (rms 0).
// It depends on fixed_pattern_seed, prnu_rms and dsnu_rms only: compute it
// once per chip and pass it to expected_electrons.
struct FixedPattern {
  std::vector<double> prnu;
  std::vector<double> dsnu;
};
FixedPattern fixed_pattern(const CcdGeometry& ccd, const Tcd1304Electronics& electronics);

// Noise-free expected electrons per effective pixel: every emitter's image
// (and its stray ghost), ambient, dark signal, fixed pattern, without
// saturation. For the Cramér–Rao bound and for tests.
std::vector<double> expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                                       std::span<const LineEmitter> emitters,
                                       const RenderConditions& conditions,
                                       const Tcd1304Electronics& electronics);
// The same with the chip's precomputed fixed pattern (fixed_pattern(ccd,
// electronics); a vector of another size than ccd.effective_pixels aborts).
std::vector<double> expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                                       std::span<const LineEmitter> emitters,
                                       const RenderConditions& conditions,
                                       const Tcd1304Electronics& electronics,
                                       const FixedPattern& pattern);
// The same into `out` (size ccd.effective_pixels, else abort): no allocation.
void expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                        std::span<const LineEmitter> emitters, const RenderConditions& conditions,
                        const Tcd1304Electronics& electronics, const FixedPattern& pattern,
                        std::span<double> out);

// Variance (e⁻²) of a pixel's reading whose expected charge is mean_e:
// shot noise, read noise and ADC quantisation (gain²/12).
double pixel_variance_e2(double mean_e, const Tcd1304Electronics& electronics);

// One raw line (ccd.raw_elements counts) of one unit. Preconditions:
// validate_render_inputs(...) succeeds (checked; violations abort).
std::vector<std::uint16_t> render_raw_line(const UnitModel& unit, const CcdGeometry& ccd,
                                           std::span<const LineEmitter> emitters,
                                           const RenderConditions& conditions,
                                           const Tcd1304Electronics& electronics,
                                           std::mt19937_64& rng);

// The same from precomputed expected electrons per effective pixel (size
// ccd.effective_pixels), writing into raw (size ccd.raw_elements).
void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& conditions,
                                   const Tcd1304Electronics& electronics, std::mt19937_64& rng,
                                   std::span<std::uint16_t> raw);
// The same with the line's noise stream chosen by `noise_seed` (the overload
// above takes it as one draw of rng): a caller that already has a seed per
// line (the simulator's per-unit streams) builds no generator per line.
void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& conditions,
                                   const Tcd1304Electronics& electronics,
                                   std::uint64_t noise_seed, std::span<std::uint16_t> raw);

// The standard normals the line of `noise_seed` draws first, one per raw
// element in output order (out.size() of them): computed ahead (another
// thread, while the scene is not known yet), they make the render below
// cheaper and give the same line.
void line_noise_normals(std::uint64_t noise_seed, std::span<double> out);
// The same line as the overload above, with `normals` =
// line_noise_normals(noise_seed, ...) of raw.size() elements (empty: drawn
// here). A line that needs the exact noise path somewhere (a mean near full
// well, a skewed low signal) draws its own stream and ignores them.
// Precondition: normals empty or of raw.size() elements (checked; aborts).
void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& conditions,
                                   const Tcd1304Electronics& electronics,
                                   std::uint64_t noise_seed, std::span<std::uint16_t> raw,
                                   std::span<const double> normals);

}  // namespace ypsrig::solver

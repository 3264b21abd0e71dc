#include "ypsrig/solver/line_render.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <boost/random/normal_distribution.hpp>
#include <boost/random/taus88.hpp>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <string>

namespace ypsrig::solver {
namespace {

constexpr double kMinIntegrationS = 10e-6;  // TCD1304 minimum (HARDWARE.md)

double phi_cdf(double t) {
  return 0.5 * std::erfc(-t / std::numbers::sqrt2);
}

// Antiderivative in x of Phi(x / sigma): sigma (t Phi(t) + phi(t)), t = x / sigma.
double psi(double x, double sigma) {
  const double t = x / sigma;
  const double pdf = std::exp(-0.5 * t * t) * 0.5 * std::numbers::inv_sqrtpi * std::numbers::sqrt2;
  return sigma * (t * phi_cdf(t) + pdf);
}

double image_distance_mm(const UnitModel& unit, const LensOptics& optics) {
  if (optics.image_distance_mm) return *optics.image_distance_mm;
  if (unit.physical()) return unit.physical()->f_mm;
  if (unit.lcoef4()) return unit.lcoef4()->f_mm;
  const double l7 = unit.linear().L[6];
  return l7 < 0 ? -1.0 / l7 : 38.0;
}

// Depth along the optical axis and distance from the lens principal point.
struct Sight {
  double depth_mm, range_mm;
};

std::optional<Sight> sight(const UnitModel& unit, const Vec3& p, double f_mm, double y_mm) {
  if (unit.physical()) {
    const UnitFrame fr = unit_frame(*unit.physical());
    const Vec3 d = p - fr.C;
    const double depth = fr.e_z.dot(d);
    if (!(depth > 0)) return std::nullopt;
    return Sight{depth, d.norm()};
  }
  // Linear models: the dlt7 denominator is -depth / (e_z·C) with e_z·C ~ f;
  // the obliquity is taken in the measuring plane only.
  const auto& L = unit.linear().L;
  const double den = L[4] * p.x() + L[5] * p.y() + L[6] * p.z() + 1.0;
  if (!(den < 0)) return std::nullopt;
  const double depth = -den * f_mm;
  const double tan_a = y_mm / f_mm;
  return Sight{depth, depth * std::sqrt(1.0 + tan_a * tan_a)};
}

Error bad(const std::string& where, const std::string& message) {
  return Error{ErrorCode::kInvalidArgument, message, false, {}, where};
}

}  // namespace

Result<void> validate_render_inputs(const CcdGeometry& ccd, const RenderConditions& c,
                                    const Tcd1304Electronics& e) {
  auto num = [](double v) { return std::to_string(v); };
  if (ccd.effective_pixels < 1 || ccd.leading_elements + ccd.effective_pixels > ccd.raw_elements ||
      ccd.shielded_first < 0 || ccd.shielded_last < ccd.shielded_first ||
      ccd.shielded_last >= ccd.leading_elements)
    return fail(bad("ccd",
                    "raw line layout is inconsistent (effective pixels, leading and "
                    "shielded elements must fit in raw_elements)"));
  if (!(c.integration_s >= kMinIntegrationS))
    return fail(bad("integration_s", "integration time " + num(c.integration_s) +
                                         " s is below the TCD1304 minimum of 10 µs"));
  if (!(c.ambient_e_per_px_per_s >= 0))
    return fail(bad("ambient_e_per_px_per_s",
                    "ambient must be >= 0, got " + num(c.ambient_e_per_px_per_s)));
  if (!(c.optics.psf_sigma_px > 0))
    return fail(bad("psf_sigma_px",
                    "point spread sigma must be > 0 px, got " + num(c.optics.psf_sigma_px)));
  if (!(c.optics.aperture_mm >= 0) || !(c.optics.focus_distance_mm > 0))
    return fail(bad("optics", "aperture must be >= 0 and focus distance > 0"));
  if (c.optics.image_distance_mm && !(*c.optics.image_distance_mm > 0))
    return fail(bad("image_distance_mm", "lens-to-CCD distance must be > 0"));
  if (c.stray && (!(c.stray->fraction >= 0) || !(c.stray->extra_sigma_px >= 0)))
    return fail(bad("stray", "reflection fraction and extra blur must be >= 0"));
  if (e.adc_bits < 8 || e.adc_bits > 16)
    return fail(bad("adc_bits", "ADC bits must be 8..16, got " + std::to_string(e.adc_bits)));
  if (!(e.gain_e_per_adu > 0) || !(e.full_well_e > 0) || !(e.read_noise_e >= 0) ||
      !(e.dark_current_e_per_s >= 0) || !(e.prnu_rms >= 0) || !(e.dsnu_rms >= 0) ||
      !(e.nonlinearity >= 0 && e.nonlinearity < 0.5))
    return fail(bad("electronics",
                    "gain and full well must be > 0; noise, dark current, "
                    "fixed pattern >= 0; non-linearity in [0, 0.5)"));
  if (!(e.dark_level_adu >= 0 && e.dark_level_adu <= e.adc_max()))
    return fail(bad("dark_level_adu", "dark level " + num(e.dark_level_adu) +
                                          " is outside the ADC range 0.." +
                                          std::to_string(e.adc_max())));
  return {};
}

std::optional<LineImage> line_image(const UnitModel& unit, const CcdGeometry& ccd,
                                    const LineEmitter& emitter, const RenderConditions& c) {
  const auto y = unit.project_mm(emitter.p_body_mm);
  if (!y) return std::nullopt;
  const double f = image_distance_mm(unit, c.optics);
  const auto s = sight(unit, emitter.p_body_mm, f, *y);
  if (!s) return std::nullopt;
  const double D = s->depth_mm;
  const double Df = c.optics.focus_distance_mm;
  const double F = f * Df / (f + Df);  // focuses Df at f: F·Df/(Df - F) = f
  LineImage img;
  img.u_px = ccd.u_from_y(*y);
  img.emitter_width_px = emitter.diameter_mm * f / D / ccd.pitch_mm;
  img.blur_px = c.optics.aperture_mm * std::abs(1.0 - f / F + f / D) / ccd.pitch_mm;
  img.psf_sigma_px = c.optics.psf_sigma_px;
  const double cos_obliquity = D / s->range_mm;
  const double r_m = s->range_mm / 1000.0;
  img.electrons = emitter.intensity_e_per_s * c.integration_s * cos_obliquity / (r_m * r_m);
  return img;
}

void add_line_profile_e(const LineImage& img, std::span<double> out) {
  const int n = static_cast<int>(out.size());
  if (!(img.electrons > 0) || n == 0) return;
  const double sigma = img.psf_sigma_px, b = img.blur_px, re = 0.5 * img.emitter_width_px;
  // Phi(-6) = 1e-9: the kernel's mass left out, far below the ~1e-6 the
  // quadrature is exact to.
  const double kernel_reach = 0.5 * b + 6.0 * sigma + 1.0;
  const double reach = re + kernel_reach;
  const int lo = std::max(0, static_cast<int>(std::floor(img.u_px - reach)));
  const int hi = std::min(n - 1, static_cast<int>(std::ceil(img.u_px + reach)));
  if (lo > hi) return;
  // Gauss–Chebyshev (second kind) nodes for the semi-ellipse, spaced well
  // below the smoothing width so the quadrature ripple is negligible.
  const double smooth = std::sqrt(sigma * sigma + b * b / 12.0);
  const int nodes =
      re > 0 ? std::clamp(static_cast<int>(std::ceil(4.0 * re / smooth)) + 1, 1, 512) : 1;
  double wsum = 0;
  for (int k = 1; k <= nodes; ++k) {
    const double s = std::sin(k * std::numbers::pi / (nodes + 1));
    wsum += s * s;
  }
  const bool tiny_blur = b < 1e-4;
  for (int k = 1; k <= nodes; ++k) {
    const double ang = k * std::numbers::pi / (nodes + 1);
    const double w = std::sin(ang) * std::sin(ang) / wsum * img.electrons;
    const double centre = img.u_px + (re > 0 ? re * std::cos(ang) : 0.0);
    // Pixel j spans [j - 0.5, j + 0.5]; F(x) is the kernel's cumulative.
    auto cumulative = [&](double x) {
      if (tiny_blur) return phi_cdf(x / sigma);
      return (psi(x + 0.5 * b, sigma) - psi(x - 0.5 * b, sigma)) / b;
    };
    // Beyond kernel_reach on either side this node's kernel is 0 (1) to
    // within 1e-9: only the pixels inside it change.
    const int jlo = std::max(lo, static_cast<int>(std::floor(centre - kernel_reach)));
    const int jhi = std::min(hi, static_cast<int>(std::ceil(centre + kernel_reach)));
    double prev = cumulative(jlo - 0.5 - centre);
    for (int j = jlo; j <= jhi; ++j) {
      const double next = cumulative(j + 0.5 - centre);
      out[static_cast<std::size_t>(j)] += w * (next - prev);
      prev = next;
    }
  }
}

namespace {

std::vector<double> pattern(std::uint64_t seed, std::size_t n, double rms) {
  if (rms <= 0) return {};
  std::vector<double> g(n);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  for (auto& v : g) v = std::max(0.0, 1.0 + rms * z(rng));
  return g;
}

// splitmix64 (Steele, Lea and Flood's SplittableRandom output function): well
// mixed words from a counter, to seed the noise engine from one draw.
std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t x = (state += 0x9E3779B97F4A7C15ull);
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The pixel noise engine: L'Ecuyer's taus88 (Boost.Random), a maximally
// equidistributed combined Tausworthe generator, period 2^88. Under the
// ziggurat it is twice as fast as std::mt19937_64 and as fast as libstdc++'s
// SIMD Mersenne twister (bench/bench_lines.cpp), and its three-word state
// seeds in nanoseconds (the SIMD twister's 624 words took a tenth of a line's
// time). Its weakness, F2-linearity, is the Mersenne twister's too and is
// invisible in pixel noise. Seeded from one draw of the caller's rng through
// splitmix64, so each line has its own of 2^64 streams.
boost::random::taus88 noise_engine(std::mt19937_64& rng) {
  std::uint64_t state = rng();
  const std::uint64_t a = splitmix64(state), b = splitmix64(state);
  const std::array<std::uint32_t, 3> words{static_cast<std::uint32_t>(a),
                                           static_cast<std::uint32_t>(a >> 32),
                                           static_cast<std::uint32_t>(b)};
  auto first = words.begin();
  boost::random::taus88 eng;
  eng.seed(first, words.end());
  return eng;
}

// The means m for which one Gaussian N(m, m + r²) stands in for shot + read
// noise: no clipping (m + kClipMarginSigmas·sqrt(m) < full well, no
// non-linearity) and skewness m / (m + r²)^1.5 <= kMaxNoiseSkewness. The
// skewness rises from 0 to its maximum 2 / (3^1.5 r) at m = 2r² and falls
// after, so it exceeds the bound on one interval (above, below) at most.
struct GaussianRange {
  double clip = 0;               // m < clip
  double above = 0, below = -1;  // not inside (above, below)
  bool contains(double m) const { return m < clip && !(m > above && m < below); }
};

GaussianRange single_gaussian_range(const Tcd1304Electronics& e) {
  GaussianRange g;
  if (e.nonlinearity > 0) return g;  // clip = 0: the exact path everywhere
  const double k = kClipMarginSigmas;
  const double sqrt_clip = 0.5 * (-k + std::sqrt(k * k + 4.0 * e.full_well_e));
  g.clip = sqrt_clip * sqrt_clip;
  const double r2 = e.read_noise_e * e.read_noise_e;
  auto skew = [&](double m) { return m > 0 ? m / std::pow(m + r2, 1.5) : 0.0; };
  const double peak = 2.0 * r2;
  if (r2 > 0 && skew(peak) <= kMaxNoiseSkewness) return g;
  // Bisection on each side of the peak; the skewness < m^-1/2, so the bound
  // holds from 1/k² on.
  auto crossing = [&](double lo, double hi, bool rising) {
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (lo + hi);
      ((skew(mid) > kMaxNoiseSkewness) == rising ? hi : lo) = mid;
    }
    return rising ? lo : hi;
  };
  const double far = std::max(peak, 1.0 / (kMaxNoiseSkewness * kMaxNoiseSkewness));
  g.above = r2 > 0 ? crossing(0.0, peak, true) : 0.0;
  g.below = crossing(peak, far, false);
  return g;
}

}  // namespace

FixedPattern fixed_pattern(const CcdGeometry& ccd, const Tcd1304Electronics& e) {
  const auto n = static_cast<std::size_t>(std::max(0, ccd.effective_pixels));
  // PRNU and DSNU come from distinct streams of the chip's seed.
  return {pattern(e.fixed_pattern_seed, n, e.prnu_rms),
          pattern(~e.fixed_pattern_seed, n, e.dsnu_rms)};
}

std::vector<double> expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                                       std::span<const LineEmitter> emitters,
                                       const RenderConditions& c, const Tcd1304Electronics& e) {
  return expected_electrons(unit, ccd, emitters, c, e, fixed_pattern(ccd, e));
}

std::vector<double> expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                                       std::span<const LineEmitter> emitters,
                                       const RenderConditions& c, const Tcd1304Electronics& e,
                                       const FixedPattern& fp) {
  std::vector<double> light(static_cast<std::size_t>(std::max(0, ccd.effective_pixels)));
  expected_electrons(unit, ccd, emitters, c, e, fp, light);
  return light;
}

void expected_electrons(const UnitModel& unit, const CcdGeometry& ccd,
                        std::span<const LineEmitter> emitters, const RenderConditions& c,
                        const Tcd1304Electronics& e, const FixedPattern& fp,
                        std::span<double> light) {
  const auto n = static_cast<std::size_t>(ccd.effective_pixels);
  if ((!fp.prnu.empty() && fp.prnu.size() != n) || (!fp.dsnu.empty() && fp.dsnu.size() != n) ||
      light.size() != n) {
    std::cerr << "expected_electrons: the fixed pattern or the output does not match the CCD "
                 "layout\n";
    std::abort();
  }
  std::fill(light.begin(), light.end(), c.ambient_e_per_px_per_s * c.integration_s);
  for (const auto& em : emitters) {
    const auto img = line_image(unit, ccd, em, c);
    if (!img) continue;
    add_line_profile_e(*img, light);
    if (c.stray && c.stray->fraction > 0) {
      LineImage ghost = *img;
      ghost.u_px += c.stray->shift_px;
      ghost.electrons *= c.stray->fraction;
      ghost.psf_sigma_px = std::hypot(img->psf_sigma_px, c.stray->extra_sigma_px);
      add_line_profile_e(ghost, light);
    }
  }
  const double dark = e.dark_current_e_per_s * c.integration_s;
  if (!fp.prnu.empty())
    for (std::size_t j = 0; j < n; ++j) light[j] *= fp.prnu[j];
  if (fp.dsnu.empty())
    for (std::size_t j = 0; j < n; ++j) light[j] += dark;
  else
    for (std::size_t j = 0; j < n; ++j) light[j] += dark * fp.dsnu[j];
}

double pixel_variance_e2(double mean_e, const Tcd1304Electronics& e) {
  return std::max(0.0, mean_e) + e.read_noise_e * e.read_noise_e +
         e.gain_e_per_adu * e.gain_e_per_adu / 12.0;
}

void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& c, const Tcd1304Electronics& e,
                                   std::mt19937_64& rng, std::span<std::uint16_t> raw) {
  if (const auto ok = validate_render_inputs(ccd, c, e); !ok) {
    std::cerr << "render_raw_line: " << ok.error().describe() << "\n";
    std::abort();
  }
  if (expected_e.size() != static_cast<std::size_t>(ccd.effective_pixels) ||
      raw.size() != static_cast<std::size_t>(ccd.raw_elements)) {
    std::cerr << "render_raw_line: buffer sizes do not match the CCD layout\n";
    std::abort();
  }
  const auto n = static_cast<std::size_t>(ccd.raw_elements);
  const double dark = e.dark_current_e_per_s * c.integration_s;
  // Expected charge of raw element i: effective pixels their light and dark
  // signal, shielded elements the dark signal, dummy elements none.
  const auto lead = static_cast<std::size_t>(ccd.leading_elements);
  auto mean_of = [&](std::size_t i) {
    if (i >= lead && i - lead < expected_e.size()) return std::max(0.0, expected_e[i - lead]);
    const auto k = static_cast<int>(i);
    return k >= ccd.shielded_first && k <= ccd.shielded_last ? dark : 0.0;
  };
  auto noise = noise_engine(rng);
  boost::random::normal_distribution<double> normal(0.0, 1.0);
  const double r2 = e.read_noise_e * e.read_noise_e;
  const double inv_gain = 1.0 / e.gain_e_per_adu;
  const double adc_max = e.adc_max();
  // Clamped first, so that v + 0.5 truncated is round-half-up (std::round for
  // v >= 0) without a libm call.
  auto counts = [&](double electrons) {
    const double v = std::clamp(e.dark_level_adu - electrons * inv_gain, 0.0, adc_max);
    return static_cast<std::uint16_t>(v + 0.5);
  };
  const GaussianRange ok = single_gaussian_range(e);
  const double poisson_gaussian_from = 1.0 / (kMaxNoiseSkewness * kMaxNoiseSkewness);

  // Blocks on the stack (no allocation per line): one standard normal per
  // element first (the generator's loop), every element as one Gaussian
  // N(m, m + r²) in a branch-free loop (Eigen: SIMD sqrt), then the elements
  // where that is not good enough take the exact path.
  constexpr std::size_t kBlock = 256;
  using Block = Eigen::Array<double, kBlock, 1>;
  Block m, z, adu;
  for (std::size_t b0 = 0; b0 < n; b0 += kBlock) {
    const std::size_t len = std::min(kBlock, n - b0);
    for (std::size_t k = 0; k < len; ++k) {
      m[static_cast<Eigen::Index>(k)] = mean_of(b0 + k);
      z[static_cast<Eigen::Index>(k)] = normal(noise);
    }
    for (std::size_t k = len; k < kBlock; ++k)
      m[static_cast<Eigen::Index>(k)] = z[static_cast<Eigen::Index>(k)] = 0;
    adu = (e.dark_level_adu - (m + (m + r2).sqrt() * z) * inv_gain).max(0.0).min(adc_max) + 0.5;
    for (std::size_t k = 0; k < len; ++k) {
      const auto ki = static_cast<Eigen::Index>(k);
      raw[b0 + k] = static_cast<std::uint16_t>(adu[ki]);
      const double mk = m[ki];
      if (ok.contains(mk)) continue;
      // The signal alone: Poisson, or Gaussian where its skewness 1/sqrt(m)
      // is within the bound; clipped at full well, compressed; then the read
      // noise (this element's normal).
      double sig = 0;
      if (mk >= poisson_gaussian_from)
        sig = std::max(0.0, mk + std::sqrt(mk) * normal(noise));
      else if (mk > 0)
        sig = static_cast<double>(std::poisson_distribution<long>(mk)(noise));
      sig = std::min(sig, e.full_well_e);
      if (e.nonlinearity > 0) sig *= 1.0 - e.nonlinearity * sig / e.full_well_e;
      raw[b0 + k] = counts(sig + e.read_noise_e * z[ki]);
    }
  }
}

std::vector<std::uint16_t> render_raw_line(const UnitModel& unit, const CcdGeometry& ccd,
                                           std::span<const LineEmitter> emitters,
                                           const RenderConditions& c, const Tcd1304Electronics& e,
                                           std::mt19937_64& rng) {
  const auto expected = expected_electrons(unit, ccd, emitters, c, e);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(ccd.raw_elements));
  render_raw_line_from_expected(expected, ccd, c, e, rng, raw);
  return raw;
}

}  // namespace ypsrig::solver

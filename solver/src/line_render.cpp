#include "ypsrig/solver/line_render.hpp"

#include "line_profile_math.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <string>

namespace ypsrig::solver {
namespace {

constexpr double kMinIntegrationS = 10e-6;  // TCD1304 minimum (HARDWARE.md)

using detail::kInvSqrt2Pi;
using detail::phi_cdf;

// Phi(t) and its antiderivative psi(t) = t Phi(t) + phi(t) (the static
// profile's cumulatives) without a libm call per point: a table at t0 = k/8
// on [-kEnd, kEnd] holds psi's Taylor coefficients a_n = psi^(n)(t0)/n!
// (a_1 = Phi(t0) from erfc; psi^(n) = (-1)^n He_{n-2}(t) phi(t) for n >= 2,
// He the Hermite polynomials), summed to n = 8 at |t - t0| <= 1/16: the
// truncation is < 1e-15 for psi and < 3e-14 for Phi, far below the ~1e-6
// the quadrature is exact to. Beyond the table Phi is 0 or 1 (Phi(-12) =
// 2e-33) and psi 0 or t.
class PhiTable {
 public:
  static constexpr double kEnd = 12.0;
  static constexpr int kPerUnit = 8;
  static constexpr int kTerms = 8;  // a_1 .. a_8 (psi and cdf sum them written out)

  PhiTable() {
    for (int k = 0; k < kNodes; ++k) {
      Node& n = nodes_[static_cast<std::size_t>(k)];
      const double t = -kEnd + static_cast<double>(k) / kPerUnit;
      const double pdf = kInvSqrt2Pi * std::exp(-0.5 * t * t);
      n.t0 = t;
      n.a[0] = phi_cdf(t);
      n.psi0 = t * n.a[0] + pdf;
      double he_prev = 0, he = 1, fact = 1;  // He_{m-1}, He_m (m = 0), n!
      for (int m = 2; m <= kTerms; ++m) {
        fact *= m;
        const double sign = m % 2 == 0 ? 1.0 : -1.0;
        n.a[static_cast<std::size_t>(m - 1)] = sign * he * pdf / fact;  // He_{m-2}
        const double next = t * he - (m - 2) * he_prev;                 // He_{m-1}
        he_prev = he;
        he = next;
      }
    }
  }
  double psi(double t) const {
    if (!(t > -kEnd)) return 0.0;
    if (t >= kEnd) return t;
    const Node& n = node(t);
    const double d = t - n.t0;
    const auto& a = n.a;  // Horner written out: -O2 keeps a loop rolled
    return n.psi0 +
           d * (a[0] +
                d * (a[1] +
                     d * (a[2] + d * (a[3] + d * (a[4] + d * (a[5] + d * (a[6] + d * a[7])))))));
  }
  double cdf(double t) const {
    if (!(t > -kEnd)) return 0.0;
    if (t >= kEnd) return 1.0;
    const Node& n = node(t);
    const double d = t - n.t0;
    const auto& a = n.a;
    return a[0] + d * (2 * a[1] +
                       d * (3 * a[2] +
                            d * (4 * a[3] +
                                 d * (5 * a[4] + d * (6 * a[5] + d * (7 * a[6] + d * 8 * a[7]))))));
  }

 private:
  static constexpr int kNodes = static_cast<int>(2 * kEnd) * kPerUnit + 1;
  struct Node {
    double t0, psi0;
    std::array<double, kTerms> a;
  };
  const Node& node(double t) const {  // the nearest node; -kEnd < t < kEnd
    return nodes_[static_cast<std::size_t>((t + kEnd) * kPerUnit + 0.5)];
  }
  std::array<Node, static_cast<std::size_t>(kNodes)> nodes_{};
};

const PhiTable& phi_table() {
  static const PhiTable kTable;
  return kTable;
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

// Gauss–Chebyshev (second kind) nodes for a semi-ellipse of half-width re
// (px), spaced well below the smoothing width sqrt(sigma² + b²/12) so the
// quadrature ripple is negligible: node k = 1..count sits at u + re·cos(θ_k)
// with weight sin²θ_k / wsum. A smear box does not count in the spacing: its
// sharp ends do not smooth the ripple, only the Gaussian and blur do.
struct EllipseNodes {
  int count = 1;
  double wsum = 0;
  double angle(int k) const { return k * std::numbers::pi / (count + 1); }
};

EllipseNodes ellipse_nodes(double re, double sigma, double b) {
  EllipseNodes q;
  const double smooth = std::sqrt(sigma * sigma + b * b / 12.0);
  q.count = re > 0 ? std::clamp(static_cast<int>(std::ceil(4.0 * re / smooth)) + 1, 1, 512) : 1;
  for (int k = 1; k <= q.count; ++k) {
    const double s = std::sin(q.angle(k));
    q.wsum += s * s;
  }
  return q;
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
  if (!emitter.v_body_mm_per_s.isZero()) {
    const Vec3 half_path = 0.5 * c.integration_s * emitter.v_body_mm_per_s;
    const auto y_start = unit.project_mm(emitter.p_body_mm - half_path);
    const auto y_end = unit.project_mm(emitter.p_body_mm + half_path);
    if (!y_start || !y_end || !sight(unit, emitter.p_body_mm - half_path, f, *y_start) ||
        !sight(unit, emitter.p_body_mm + half_path, f, *y_end))
      return std::nullopt;
    const double u_start = ccd.u_from_y(*y_start), u_end = ccd.u_from_y(*y_end);
    img.u_px = 0.5 * (u_start + u_end);
    img.smear_px = u_end - u_start;
  }
  img.emitter_width_px = emitter.diameter_mm * f / D / ccd.pitch_mm;
  img.blur_px = c.optics.aperture_mm * std::abs(1.0 - f / F + f / D) / ccd.pitch_mm;
  img.psf_sigma_px = c.optics.psf_sigma_px;
  const double cos_obliquity = D / s->range_mm;
  const double r_m = s->range_mm / 1000.0;
  img.electrons = emitter.intensity_e_per_s * c.integration_s * cos_obliquity / (r_m * r_m);
  return img;
}

namespace {

// The smeared profile: as the static one below, with the kernel's cumulative
// that of box(blur) * box(smear) * Gaussian, evaluated point by point (no
// stepped exponentials: the smeared path is not the simulator's hot path).
void add_smeared_profile_e(const LineImage& img, std::span<double> out) {
  const int n = static_cast<int>(out.size());
  const double sigma = img.psf_sigma_px, b = img.blur_px, re = 0.5 * img.emitter_width_px;
  const double l = std::abs(img.smear_px);
  const double kernel_reach = 0.5 * (b + l) + 6.0 * sigma + 1.0;
  const double reach = re + kernel_reach;
  const int lo = std::max(0, static_cast<int>(std::floor(img.u_px - reach)));
  const int hi = std::min(n - 1, static_cast<int>(std::ceil(img.u_px + reach)));
  if (lo > hi) return;
  const EllipseNodes q = ellipse_nodes(re, sigma, b);
  // A blur below 1e-4 px is dropped, as on the static path.
  auto cumulative = [&](double x) { return detail::box_box_gauss_cumulative(x, b, l, sigma); };
  for (int k = 1; k <= q.count; ++k) {
    const double ang = q.angle(k);
    const double w = std::sin(ang) * std::sin(ang) / q.wsum * img.electrons;
    const double centre = img.u_px + (re > 0 ? re * std::cos(ang) : 0.0);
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

}  // namespace

void add_line_profile_e(const LineImage& img, std::span<double> out) {
  const int n = static_cast<int>(out.size());
  if (!(img.electrons > 0) || n == 0) return;
  if (std::abs(img.smear_px) >= kMinSmearPx) {
    add_smeared_profile_e(img, out);
    return;
  }
  const double sigma = img.psf_sigma_px, b = img.blur_px, re = 0.5 * img.emitter_width_px;
  // Phi(-6) = 1e-9: the kernel's mass left out, far below the ~1e-6 the
  // quadrature is exact to.
  const double kernel_reach = 0.5 * b + 6.0 * sigma + 1.0;
  const double reach = re + kernel_reach;
  const int lo = std::max(0, static_cast<int>(std::floor(img.u_px - reach)));
  const int hi = std::min(n - 1, static_cast<int>(std::ceil(img.u_px + reach)));
  if (lo > hi) return;
  const EllipseNodes q = ellipse_nodes(re, sigma, b);
  const bool tiny_blur = b < 1e-4;
  const PhiTable& tab = phi_table();
  const double inv_sigma = 1.0 / sigma, sigma_over_b = tiny_blur ? 0.0 : sigma / b;
  for (int k = 1; k <= q.count; ++k) {
    const double ang = q.angle(k);
    const double w = std::sin(ang) * std::sin(ang) / q.wsum * img.electrons;
    const double centre = img.u_px + (re > 0 ? re * std::cos(ang) : 0.0);
    // Beyond kernel_reach on either side this node's kernel is 0 (1) to
    // within 1e-9: only the pixels inside it change.
    const int jlo = std::max(lo, static_cast<int>(std::floor(centre - kernel_reach)));
    const int jhi = std::min(hi, static_cast<int>(std::ceil(centre + kernel_reach)));
    // Pixel j spans [j - 0.5, j + 0.5]; F(x) is the kernel's cumulative, at
    // x = jlo - 0.5 - centre + k for k = 0, 1, ... in turn: Phi(x / sigma),
    // or with a blur box (psi((x + b/2) / sigma) - psi((x - b/2) / sigma)) sigma / b.
    const double x0 = jlo - 0.5 - centre;
    int step = 0;
    auto cumulative = [&]() {
      const double x = x0 + step++;
      if (tiny_blur) return tab.cdf(x * inv_sigma);
      return sigma_over_b *
             (tab.psi((x + 0.5 * b) * inv_sigma) - tab.psi((x - 0.5 * b) * inv_sigma));
    };
    double prev = cumulative();
    for (int j = jlo; j <= jhi; ++j) {
      const double next = cumulative();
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

// The pixel noise of one line: splitmix64 (Steele, Lea and Flood's
// SplittableRandom: a Weyl sequence through a 64-bit mixer, period 2^64,
// passes BigCrush) seeded from one draw of the caller's rng, so each line has
// its own of 2^64 streams; its state is one word (seeding costs nothing).
// (wyrand, 5 instructions a draw instead of 12, was tried: ~7 % of a line's
// instructions, but another stream moves seeded statistical tests, e.g.
// test_line_peaks_smear's 1.05x bound, by their sampling error.)
// Standard normals by Marsaglia and Tsang's ziggurat with 256 layers of equal
// area under exp(-x²/2): ~99 % of the samples take one 64-bit draw (8 bits
// choose the layer, 1 bit the sign, 53 bits the abscissa) and a compare;
// the rest the exact wedge or tail test, so the distribution is exact.
class NoiseStream {
 public:
  using result_type = std::uint64_t;
  explicit NoiseStream(std::uint64_t seed) : state_(seed) {}
  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return ~result_type{0}; }
  result_type operator()() {
    std::uint64_t x = (state_ += 0x9E3779B97F4A7C15ull);
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  }
  double normal() { return normal(layers()); }
  // out[k] = a standard normal each (the tables looked up once).
  void normals(double* out, std::size_t n) {
    const Layers& z = layers();
    for (std::size_t k = 0; k < n; ++k) out[k] = normal(z);
  }

 private:
  static constexpr int kLayers = 256;
  static constexpr double kR = 3.6541528853610088;  // right edge of the base layer
  // Layer i covers abscissae [0, x[i]) between heights f[i] and f[i+1]
  // (f = exp(-x²/2), x decreasing to x[256] = 0); every layer has area v,
  // the base one (i = 0) including the tail beyond r: x[0] = v / f(r).
  struct Layers {
    std::array<double, kLayers + 1> x{}, f{};
    Layers() {
      const double fr = std::exp(-0.5 * kR * kR);
      const double v =
          kR * fr + std::sqrt(std::numbers::pi / 2) * std::erfc(kR / std::numbers::sqrt2);
      x[0] = v / fr;
      x[1] = kR;
      for (int i = 1; i + 1 < kLayers; ++i) {
        const auto k = static_cast<std::size_t>(i);
        x[k + 1] = std::sqrt(-2.0 * std::log(v / x[k] + std::exp(-0.5 * x[k] * x[k])));
      }
      x[kLayers] = 0;
      for (std::size_t k = 0; k <= kLayers; ++k) f[k] = std::exp(-0.5 * x[k] * x[k]);
      f[0] = 0;  // the base layer starts at the axis
    }
  };
  static const Layers& layers() {
    static const Layers kTables;
    return kTables;
  }
  double normal(const Layers& z) {
    const std::uint64_t b = (*this)();
    const auto i = static_cast<std::size_t>(b & 0xFF);
    const double x = static_cast<double>(b >> 11) * 0x1.0p-53 * z.x[i];
    if (x < z.x[i + 1]) [[likely]]  // inside the layer's rectangle
      // The sign bit set from bit 8, without a branch: the bit is random, so
      // a branch on it is mispredicted half the time (the same value as -x).
      return std::bit_cast<double>(std::bit_cast<std::uint64_t>(x) ^ ((b & 0x100) << 55));
    return edge(z, i, x, (b & 0x100) ? -1.0 : 1.0);
  }
  // The ~1 % outside the rectangles: the tail beyond r (Marsaglia 1964), the
  // wedge between a rectangle and the curve, else a fresh draw.
  [[gnu::noinline]] double edge(const Layers& z, std::size_t i, double x, double sign) {
    for (;;) {
      if (i == 0) {
        double a, c;
        do {
          a = -std::log(open_unit()) / kR;
          c = -std::log(open_unit());
        } while (c + c < a * a);
        return sign * (kR + a);
      }
      if (z.f[i] + unit() * (z.f[i + 1] - z.f[i]) < std::exp(-0.5 * x * x)) return sign * x;
      const std::uint64_t b = (*this)();
      i = static_cast<std::size_t>(b & 0xFF);
      sign = (b & 0x100) ? -1.0 : 1.0;
      x = static_cast<double>(b >> 11) * 0x1.0p-53 * z.x[i];
      if (x < z.x[i + 1]) return sign * x;
    }
  }
  double unit() { return static_cast<double>((*this)() >> 11) * 0x1.0p-53; }             // [0, 1)
  double open_unit() { return static_cast<double>(((*this)() >> 11) + 1) * 0x1.0p-53; }  // (0, 1]

  std::uint64_t state_;
};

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
  // Eigen maps for the whole-line passes: SIMD at -O2 (where g++ 12 leaves
  // these loops scalar), the same operations per element as plain loops.
  using Line = Eigen::Map<Eigen::ArrayXd>;
  using ConstLine = Eigen::Map<const Eigen::ArrayXd>;
  const auto len = static_cast<Eigen::Index>(n);
  Line px(light.data(), len);
  px.setConstant(c.ambient_e_per_px_per_s * c.integration_s);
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
  if (!fp.prnu.empty() && !fp.dsnu.empty()) {  // one pass (the sim's chips have both)
    px = px * ConstLine(fp.prnu.data(), len) + dark * ConstLine(fp.dsnu.data(), len);
    return;
  }
  if (!fp.prnu.empty()) px *= ConstLine(fp.prnu.data(), len);
  if (fp.dsnu.empty())
    px += dark;
  else
    px += dark * ConstLine(fp.dsnu.data(), len);
}

double pixel_variance_e2(double mean_e, const Tcd1304Electronics& e) {
  return std::max(0.0, mean_e) + e.read_noise_e * e.read_noise_e +
         e.gain_e_per_adu * e.gain_e_per_adu / 12.0;
}

void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& c, const Tcd1304Electronics& e,
                                   std::mt19937_64& rng, std::span<std::uint16_t> raw) {
  render_raw_line_from_expected(expected_e, ccd, c, e, std::uint64_t{rng()}, raw);
}

void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& c, const Tcd1304Electronics& e,
                                   std::uint64_t noise_seed, std::span<std::uint16_t> raw) {
  render_raw_line_from_expected(expected_e, ccd, c, e, noise_seed, raw, {});
}

void line_noise_normals(std::uint64_t noise_seed, std::span<double> out) {
  NoiseStream noise(noise_seed);
  noise.normals(out.data(), out.size());
}

void render_raw_line_from_expected(std::span<const double> expected_e, const CcdGeometry& ccd,
                                   const RenderConditions& c, const Tcd1304Electronics& e,
                                   std::uint64_t noise_seed, std::span<std::uint16_t> raw,
                                   std::span<const double> normals) {
  if (const auto ok = validate_render_inputs(ccd, c, e); !ok) {
    std::cerr << "render_raw_line: " << ok.error().describe() << "\n";
    std::abort();
  }
  if (expected_e.size() != static_cast<std::size_t>(ccd.effective_pixels) ||
      raw.size() != static_cast<std::size_t>(ccd.raw_elements)) {
    std::cerr << "render_raw_line: buffer sizes do not match the CCD layout\n";
    std::abort();
  }
  if (!normals.empty() && normals.size() != raw.size()) {
    std::cerr << "render_raw_line: " << normals.size() << " normals drawn ahead for "
              << raw.size() << " elements\n";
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
  NoiseStream noise(noise_seed);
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

  // Does any element need the exact path? Most lines: every mean below the
  // clip (the dark signal included) and no skewness gap.
  const Eigen::Map<const Eigen::ArrayXd> expected(expected_e.data(),
                                                  static_cast<Eigen::Index>(expected_e.size()));
  const bool all_gaussian = ok.above >= ok.below && std::max(0.0, dark) < ok.clip &&
                            (expected.size() == 0 || expected.maxCoeff() < ok.clip);
  // Drawn ahead, the normals are the stream's first ones: what the blocks
  // below draw when no element takes the exact path (which draws more of
  // the stream between blocks).
  const bool drawn_ahead = all_gaussian && !normals.empty();

  // Blocks on the stack (no allocation per line): one standard normal per
  // element first (the generator's loop), every element as one Gaussian
  // N(m, m + r²) in a branch-free loop (Eigen: SIMD sqrt), then the elements
  // where that is not good enough take the exact path.
  constexpr std::size_t kEvalBlock = 256;
  using Block = Eigen::Array<double, kEvalBlock, 1>;
  Block m, z, adu;
  for (std::size_t b0 = 0; b0 < n; b0 += kEvalBlock) {
    const std::size_t len = std::min(kEvalBlock, n - b0);
    if (drawn_ahead)
      std::copy_n(normals.data() + b0, len, z.data());
    else
      noise.normals(z.data(), len);
    // The effective pixels' part of the block in one branch-free loop.
    const std::size_t eff_lo = std::clamp(lead, b0, b0 + len);
    const std::size_t eff_hi = std::clamp(lead + expected_e.size(), eff_lo, b0 + len);
    for (std::size_t k = b0; k < eff_lo; ++k) m[static_cast<Eigen::Index>(k - b0)] = mean_of(k);
    m.segment(static_cast<Eigen::Index>(eff_lo - b0), static_cast<Eigen::Index>(eff_hi - eff_lo)) =
        expected
            .segment(static_cast<Eigen::Index>(eff_lo - lead),
                     static_cast<Eigen::Index>(eff_hi - eff_lo))
            .max(0.0);
    for (std::size_t k = eff_hi; k < b0 + len; ++k)
      m[static_cast<Eigen::Index>(k - b0)] = mean_of(k);
    for (std::size_t k = len; k < kEvalBlock; ++k)
      m[static_cast<Eigen::Index>(k)] = z[static_cast<Eigen::Index>(k)] = 0;
    adu = (e.dark_level_adu - (m + (m + r2).sqrt() * z) * inv_gain).max(0.0).min(adc_max) + 0.5;
    for (std::size_t k = 0; k < len; ++k)
      raw[b0 + k] = static_cast<std::uint16_t>(adu[static_cast<Eigen::Index>(k)]);
    if (all_gaussian) continue;
    for (std::size_t k = 0; k < len; ++k) {
      const auto ki = static_cast<Eigen::Index>(k);
      const double mk = m[ki];
      if (ok.contains(mk)) continue;
      // The signal alone: Poisson, or Gaussian where its skewness 1/sqrt(m)
      // is within the bound; clipped at full well, compressed; then the read
      // noise (this element's normal).
      double sig = 0;
      if (mk >= poisson_gaussian_from)
        sig = std::max(0.0, mk + std::sqrt(mk) * noise.normal());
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

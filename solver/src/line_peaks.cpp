#include "ypsrig/solver/line_peaks.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/Dense>

#include "line_profile_math.hpp"

namespace ypsrig::solver {

const char* to_string(PeakMethod m) {
  switch (m) {
    case PeakMethod::kCentroid:
      return "centroid";
    case PeakMethod::kGaussianFit:
      return "gaussian_fit";
    case PeakMethod::kMatchedFilter:
      return "matched_filter";
  }
  return "?";
}

const char* to_string(PeakStatus s) {
  switch (s) {
    case PeakStatus::kOk:
      return "ok";
    case PeakStatus::kNone:
      return "none";
    case PeakStatus::kTooDim:
      return "too_dim";
    case PeakStatus::kSaturated:
      return "saturated";
    case PeakStatus::kMultiple:
      return "multiple";
    case PeakStatus::kTooWide:
      return "too_wide";
    case PeakStatus::kClipped:
      return "clipped";
    case PeakStatus::kSmeared:
      return "smeared";
  }
  return "?";
}

namespace {
constexpr int kBlockPad = 64;  // one block of padding after the line (last difference)
}  // namespace

LineScratch::LineScratch(const CcdGeometry& ccd)
    : signal(static_cast<std::size_t>(ccd.effective_pixels)),
      work(static_cast<std::size_t>(ccd.effective_pixels + kBlockPad)) {}

namespace {

constexpr int kBlock = 64;       // block statistics for background, noise, second peaks
constexpr int kMaxBlocks = 128;  // lines up to 8192 px
constexpr int kFlankPx = 8;      // local background on each side of the support
// E|x - y| = 2 sigma / sqrt(pi) for independent Gaussian x, y.
const double kAbsDiffToSigma = std::sqrt(std::numbers::pi) / 2.0;

Error size_error(const char* what, std::size_t got, int expected) {
  return Error{ErrorCode::kInvalidArgument,
               std::string(what) + " has " + std::to_string(got) + " elements, expected " +
                   std::to_string(expected),
               false,
               {},
               what};
}

using detail::kInvSqrt2Pi;
using detail::phi_cdf;
inline double phi_pdf(double t) {
  return kInvSqrt2Pi * std::exp(-0.5 * t * t);
}

struct BlockStats {
  float max;
  double mean;
  double sigma;  // from mean absolute first difference
};

double median_of(std::array<double, kMaxBlocks>& v, int n) {
  auto* mid = v.data() + n / 2;
  std::nth_element(v.data(), mid, v.data() + n);
  return *mid;
}

// Interpolated position where s crosses level walking from p by step (+-1);
// stops at the line ends (returns the end index then, and sets hit_end).
double crossing(std::span<const float> s, int p, int step, double level, bool* hit_end) {
  const int n = static_cast<int>(s.size());
  int j = p;
  while (j + step >= 0 && j + step < n && s[static_cast<std::size_t>(j + step)] > level) j += step;
  if (j + step < 0 || j + step >= n) {
    if (hit_end) *hit_end = true;
    return j;
  }
  const double a = s[static_cast<std::size_t>(j)], b = s[static_cast<std::size_t>(j + step)];
  const double frac = (a - level) / (a - b);
  return j + step * frac;
}

double local_background(std::span<const float> s, int lo, int hi, double fallback) {
  const int n = static_cast<int>(s.size());
  double sum = 0;
  int count = 0;
  for (int j = std::max(0, lo - kFlankPx); j < lo; ++j, ++count)
    sum += s[static_cast<std::size_t>(j)];
  for (int j = hi + 1; j <= std::min(n - 1, hi + kFlankPx); ++j, ++count)
    sum += s[static_cast<std::size_t>(j)];
  return count > 0 ? sum / count : fallback;
}

double centroid(std::span<const float> s, int lo, int hi, double bg) {
  double m0 = 0, m1 = 0;
  for (int j = lo; j <= hi; ++j) {
    const double v = s[static_cast<std::size_t>(j)] - bg;
    m0 += v;
    m1 += v * j;
  }
  return m0 != 0 ? m1 / m0 : 0.5 * (lo + hi);
}

// Gauss–Newton fit of A exp(-(j-u)^2 / 2 sg^2) + b over [lo, hi].
void gaussian_fit(std::span<const float> s, int lo, int hi, double& A, double& u, double& sg,
                  double& b) {
  for (int it = 0; it < 12; ++it) {
    Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
    Eigen::Vector4d Jtr = Eigen::Vector4d::Zero();
    const double inv_s2 = 1.0 / (sg * sg);
    for (int j = lo; j <= hi; ++j) {
      const double x = j - u;
      const double g = std::exp(-0.5 * x * x * inv_s2);
      const double r = s[static_cast<std::size_t>(j)] - (A * g + b);
      const Eigen::Vector4d d(g, A * g * x * inv_s2, A * g * x * x * inv_s2 / sg, 1.0);
      JtJ.selfadjointView<Eigen::Lower>().rankUpdate(d);
      Jtr += d * r;
    }
    const Eigen::Vector4d step = JtJ.selfadjointView<Eigen::Lower>().ldlt().solve(Jtr);
    if (!step.allFinite()) return;
    A += step[0];
    u += std::clamp(step[1], -2.0, 2.0);
    sg = std::clamp(sg + step[2], 0.3, 0.5 * (hi - lo + 1));
    b += step[3];
    if (std::abs(step[1]) < 1e-5) return;
  }
}

// Matched filter: maximise C(u) = sum_j s_j M_j(u), M_j the template T
// integrated over pixel j. C'(u) = sum_j s_j (T(j - .5 - u) - T(j + .5 - u)).
struct Template {
  double half_w;  // box half-width; 0 = Gaussian template
  double sigma;
  // T and dT/dx at x.
  void eval(double x, double& t, double& dt) const {
    if (half_w == 0) {
      const double z = x / sigma;
      if (std::abs(z) > 8) {
        t = dt = 0;
        return;
      }
      t = phi_pdf(z);
      dt = -z / sigma * t;
      return;
    }
    const double a = (x + half_w) / sigma, c = (x - half_w) / sigma;
    double ta = 0, tc = 0, da = 0, dc = 0;
    if (a > 8)
      ta = 1;
    else if (a > -8)
      ta = phi_cdf(a), da = phi_pdf(a);
    if (c > 8)
      tc = 1;
    else if (c > -8)
      tc = phi_cdf(c), dc = phi_pdf(c);
    t = ta - tc;
    dt = (da - dc) / sigma;
  }
  double reach() const { return half_w + 6 * sigma + 1; }
};

double matched_filter(std::span<const float> s, double u0, const Template& tp) {
  const int n = static_cast<int>(s.size());
  double u = u0;
  for (int it = 0; it < 8; ++it) {
    const int lo = std::max(0, static_cast<int>(std::floor(u - tp.reach())));
    const int hi = std::min(n - 1, static_cast<int>(std::ceil(u + tp.reach())));
    double g = 0, gp = 0;  // C'(u), C''(u)
    double t_prev, dt_prev;
    tp.eval(lo - 0.5 - u, t_prev, dt_prev);
    for (int j = lo; j <= hi; ++j) {
      double t, dt;
      tp.eval(j + 0.5 - u, t, dt);
      // Skip the template's flat interior and tails (differences vanish).
      const double v = s[static_cast<std::size_t>(j)];
      g += v * (t_prev - t);
      gp += v * (dt - dt_prev);  // d/du of (T(j-.5-u) - T(j+.5-u))
      t_prev = t;
      dt_prev = dt;
    }
    // Newton towards the maximum of C; if C'' is not negative, step towards C'.
    double step = gp < 0 ? -g / gp : std::copysign(0.5, g);
    step = std::clamp(step, -2.0, 2.0);
    u += step;
    if (std::abs(step) < 1e-4) break;
  }
  return u;
}

// Weighted least-squares fit of the pixel-integrated profile
//   m_j = bg + A (C(j + 1/2 - u) - C(j - 1/2 - u)),
// C the cumulative of box(w) * box(l) * N(0, s²) (a trapezoid with Gaussian
// edges: the told smear is l's start, and a free l also takes up the
// rounding of a semi-elliptic or defocused image that one box misses), over
// [lo, hi], with weights 1 / (noise² + max(0, m_j - bg) / gain) from the
// current model (shot noise; gain e⁻/ADU, 0: white). Lightly damped
// Gauss–Newton on (u, A, bg, w, l, s), forward differences for the
// derivatives. For a symmetric line the shape parameters are orthogonal to u
// in the Fisher information, so freeing them costs u no precision.
struct ProfileFit {
  double u, A, bg, w, l, s;
};

constexpr int kMaxFitPx = 256;
constexpr double kFitStopPx = 1e-4;
// The second box is fitted only on a line this many edge sigmas wide (a
// trapezoid the data can tell from a box); narrower, it stays the told smear.
constexpr double kFreeSecondBoxEdges = 6.0;  // wider windows keep the matched filter's u

// free_w / free_l false: w / l stay as given (a narrow line, whose box
// widths the data cannot tell from the Gaussian's: a free parameter there is
// a flat direction that noise wanders along).
void fit_profile(std::span<const float> sig, int lo, int hi, double noise, double gain, bool free_w,
                 bool free_l, ProfileFit& p) {
  const int m = hi - lo + 1;
  if (m < 8 || m > kMaxFitPx) return;
  constexpr double kH = 1e-4;  // px: forward differences
  constexpr int kP = 6;
  using Vec = Eigen::Matrix<double, kP, 1>;
  using Mat = Eigen::Matrix<double, kP, kP>;
  // The cumulative at the m + 1 pixel edges, at p and at p + h along u, w, l,
  // s; a pixel is the difference of its two edges (each edge computed once).
  std::array<std::array<double, kMaxFitPx + 1>, 5> edge;
  for (int it = 0; it < 8; ++it) {
    for (int k = 0; k <= m; ++k) {
      const double x = lo - 0.5 + k - p.u;
      const auto kk = static_cast<std::size_t>(k);
      edge[0][kk] = detail::box_box_gauss_cumulative(x, p.w, p.l, p.s);
      edge[1][kk] = detail::box_box_gauss_cumulative(x - kH, p.w, p.l, p.s);
      edge[2][kk] = detail::box_box_gauss_cumulative(x, p.w + kH, p.l, p.s);
      edge[3][kk] = detail::box_box_gauss_cumulative(x, p.w, p.l + kH, p.s);
      edge[4][kk] = detail::box_box_gauss_cumulative(x, p.w, p.l, p.s + kH);
    }
    Mat JtJ = Mat::Zero();
    Vec Jtr = Vec::Zero();
    for (int k = 0; k < m; ++k) {
      const auto k0 = static_cast<std::size_t>(k), k1 = k0 + 1;
      const double base = edge[0][k1] - edge[0][k0];
      const double mj = p.A * base;
      const double v = noise * noise + (gain > 0 ? std::max(0.0, mj) / gain : 0.0);
      const double r = sig[static_cast<std::size_t>(lo + k)] - (p.bg + mj);
      Vec d;
      d[0] = p.A * ((edge[1][k1] - edge[1][k0]) - base) / kH;
      d[1] = base;
      d[2] = 1.0;
      for (std::size_t q = 2; q < 5; ++q)
        d[static_cast<Eigen::Index>(q + 1)] = p.A * ((edge[q][k1] - edge[q][k0]) - base) / kH;
      JtJ.selfadjointView<Eigen::Lower>().rankUpdate(d, 1.0 / v);
      Jtr += d * (r / v);
    }
    Mat H = JtJ.selfadjointView<Eigen::Lower>();
    // Damping: the box widths' derivatives vanish at 0 (even in w and l) and
    // coincide at w = l (the kernel is symmetric in them).
    for (int k = 0; k < kP; ++k) H(k, k) = H(k, k) * (1.0 + 1e-3) + 1e-9;
    for (int k : {3, 4})
      if (!(k == 3 ? free_w : free_l)) {
        H.row(k).setZero();
        H.col(k).setZero();
        H(k, k) = 1.0;
        Jtr[k] = 0;
      }
    const Vec step = H.ldlt().solve(Jtr);
    if (!step.allFinite()) return;
    p.u += std::clamp(step[0], -1.0, 1.0);
    p.A += step[1];
    p.bg += step[2];
    p.w = std::clamp(p.w + std::clamp(step[3], -2.0, 2.0), 0.0, 1.0 * m);
    p.l = std::clamp(p.l + std::clamp(step[4], -2.0, 2.0), 0.0, 1.0 * m);
    p.s = std::clamp(p.s + std::clamp(step[5], -0.5, 0.5), 0.3, 0.5 * m);
    // Only u matters: stop once its step is a hundredth of the smallest bound
    // the tests meet (~0.01 px), whatever the shape's flat directions do.
    if (it >= 1 && std::abs(step[0]) < kFitStopPx) return;
  }
}

}  // namespace

namespace {

Result<float> check_and_reference(std::span<const std::uint16_t> raw, const CcdGeometry& ccd,
                                  std::span<const std::int32_t> dark) {
  const auto n = static_cast<std::size_t>(ccd.effective_pixels);
  if (raw.size() != static_cast<std::size_t>(ccd.raw_elements))
    return fail(size_error("raw line", raw.size(), ccd.raw_elements));
  if (!dark.empty() && dark.size() != n)
    return fail(size_error("dark line", dark.size(), ccd.effective_pixels));
  std::int32_t ref_sum = 0;
  for (int i = ccd.shielded_first; i <= ccd.shielded_last; ++i)
    ref_sum += raw[static_cast<std::size_t>(i)];
  return static_cast<float>(ref_sum) /
         static_cast<float>(ccd.shielded_last - ccd.shielded_first + 1);
}

}  // namespace

Result<float> raw_to_signal(std::span<const std::uint16_t> raw, const CcdGeometry& ccd,
                            std::span<const std::int32_t> dark, std::span<float> signal) {
  const auto ref = check_and_reference(raw, ccd, dark);
  if (!ref) return ref;
  if (signal.size() != static_cast<std::size_t>(ccd.effective_pixels))
    return fail(size_error("signal buffer", signal.size(), ccd.effective_pixels));
  const std::uint16_t* r = raw.data() + ccd.leading_elements;
  for (std::size_t j = 0; j < signal.size(); ++j)
    signal[j] =
        *ref - static_cast<float>(r[j]) - (dark.empty() ? 0.0f : static_cast<float>(dark[j]));
  return ref;
}

Result<std::vector<std::int32_t>> prepare_dark_line(std::span<const std::uint16_t> raw,
                                                    const CcdGeometry& ccd) {
  const auto n = static_cast<std::size_t>(ccd.effective_pixels);
  std::vector<float> sig(n);
  if (auto ok = raw_to_signal(raw, ccd, {}, sig); !ok) return fail(ok.error());
  std::vector<std::int32_t> dark(n);
  // std::lround without its libm call: half away from zero (a float plus or
  // minus 0.5 is exact in double, and truncation then rounds as lround).
  // Without a branch: a dark line's sign is noise, a branch on it is
  // mispredicted half the time.
  for (std::size_t j = 0; j < n; ++j) {
    const double v = sig[j];
    dark[j] = static_cast<std::int32_t>(v + std::copysign(0.5, v));
  }
  return dark;
}

namespace {

// Statistics of kBlock-pixel blocks: robust global background and noise, and
// the brightest pixel of each block for the peak and second-peak searches.
struct Blocks {
  int count = 0;
  std::array<float, kMaxBlocks> max{};
  std::array<double, kMaxBlocks> mean{}, sigma{};
};

void blocks_from_float(std::span<const float> s, Blocks& bl) {
  bl.count = std::min(kMaxBlocks, static_cast<int>(s.size()) / kBlock);
  for (int b = 0; b < bl.count; ++b) {
    const float* p = s.data() + static_cast<std::ptrdiff_t>(b) * kBlock;
    float mx = p[0];
    double sum = 0, sad = 0;
    for (int i = 0; i < kBlock; ++i) {
      mx = std::max(mx, p[i]);
      sum += p[i];
    }
    for (int i = 0; i + 1 < kBlock; ++i) sad += std::abs(p[i + 1] - p[i]);
    bl.max[static_cast<std::size_t>(b)] = mx;
    bl.mean[static_cast<std::size_t>(b)] = sum / kBlock;
    bl.sigma[static_cast<std::size_t>(b)] = sad / (kBlock - 1) * kAbsDiffToSigma;
  }
}

// The hot path: integer signal w (signal = ref + w), fixed-size block loops
// that the compiler vectorises; w has one padding element after n copying the
// last pixel so every block takes kBlock differences (the last one 0).
void blocks_from_int(const std::int32_t* w, int n, float ref, Blocks& bl) {
  bl.count = std::min(kMaxBlocks, n / kBlock);
  for (int b = 0; b < bl.count; ++b) {
    const std::int32_t* p = w + static_cast<std::ptrdiff_t>(b) * kBlock;
    std::int32_t mx = p[0], sum = 0, sad = 0;
    for (int i = 0; i < kBlock; ++i) mx = p[i] > mx ? p[i] : mx;
    for (int i = 0; i < kBlock; ++i) sum += p[i];
    for (int i = 0; i < kBlock; ++i) {
      const std::int32_t d = p[i + 1] - p[i];
      sad += d < 0 ? -d : d;
    }
    const int pairs = (b * kBlock + kBlock < n) ? kBlock : kBlock - 1;
    bl.max[static_cast<std::size_t>(b)] = ref + static_cast<float>(mx);
    bl.mean[static_cast<std::size_t>(b)] = ref + static_cast<double>(sum) / kBlock;
    bl.sigma[static_cast<std::size_t>(b)] = static_cast<double>(sad) / pairs * kAbsDiffToSigma;
  }
}

PeakResult find_peak_in(std::span<const float> s, const Blocks& bl, const PeakOptions& opt);

// One block of the integer signal w = -raw - dark and the float signal
// ref + w. Fixed trip counts and no aliasing: vectorised at -O2.
void convert_block(const std::uint16_t* __restrict r, const std::int32_t* __restrict d,
                   std::int32_t* __restrict w, float* __restrict out, float ref) {
  if (d) {
    for (int i = 0; i < kBlock; ++i) w[i] = -static_cast<std::int32_t>(r[i]) - d[i];
  } else {
    for (int i = 0; i < kBlock; ++i) w[i] = -static_cast<std::int32_t>(r[i]);
  }
  for (int i = 0; i < kBlock; ++i) out[i] = ref + static_cast<float>(w[i]);
}

}  // namespace

PeakResult find_peak(std::span<const float> s, const PeakOptions& opt) {
  Blocks bl;
  blocks_from_float(s, bl);
  return find_peak_in(s, bl, opt);
}

namespace {

PeakResult find_peak_in(std::span<const float> s, const Blocks& bl, const PeakOptions& opt) {
  PeakResult res;
  const int n = static_cast<int>(s.size());
  const int nb = bl.count;
  if (nb < 1) return res;
  const auto& bmax = bl.max;
  int best_block = 0;
  for (int b = 1; b < nb; ++b)
    if (bmax[static_cast<std::size_t>(b)] > bmax[static_cast<std::size_t>(best_block)])
      best_block = b;
  std::array<double, kMaxBlocks> tmp = bl.mean;
  const double bg0 = median_of(tmp, nb);
  tmp = bl.sigma;
  const double noise = std::max(median_of(tmp, nb), 1e-3);
  res.noise = noise;
  const int first = best_block * kBlock;  // the bound must not move with p
  int p = first;
  for (int i = first; i < first + kBlock; ++i)
    if (s[static_cast<std::size_t>(i)] > s[static_cast<std::size_t>(p)]) p = i;
  for (int i = nb * kBlock; i < n; ++i)  // tail beyond the last whole block
    if (s[static_cast<std::size_t>(i)] > s[static_cast<std::size_t>(p)]) p = i;
  const double peak = s[static_cast<std::size_t>(p)];
  const double a0 = peak - bg0;
  if (a0 < opt.detect_snr * noise) {
    res.snr = a0 / noise;
    res.background = bg0;
    return res;  // kNone
  }
  // Half-maximum crossings and the support (where the image is above the noise).
  bool clipped = false;
  const double xl = crossing(s, p, -1, bg0 + 0.5 * a0, &clipped);
  const double xr = crossing(s, p, +1, bg0 + 0.5 * a0, &clipped);
  const double fwhm = std::max(xr - xl, 0.5);
  const double tail_level = bg0 + std::max(3.0 * noise, 0.02 * a0);
  const double tl = crossing(s, static_cast<int>(std::floor(xl)) + 1, -1, tail_level, &clipped);
  const double tr = crossing(s, static_cast<int>(std::ceil(xr)) - 1, +1, tail_level, &clipped);
  const int lo = std::max(0, static_cast<int>(std::floor(tl)) - 3);
  const int hi = std::min(n - 1, static_cast<int>(std::ceil(tr)) + 3);
  clipped = clipped || lo < opt.edge_margin_px || hi > n - 1 - opt.edge_margin_px;
  const double bg = local_background(s, lo, hi, bg0);
  res.background = bg;
  res.width_px = fwhm;
  res.amplitude = peak - bg;
  res.snr = res.amplitude / noise;

  const double u0 = 0.5 * (xl + xr);
  switch (opt.method) {
    case PeakMethod::kCentroid:
      res.u_px = centroid(s, lo, hi, bg);
      break;
    case PeakMethod::kGaussianFit: {
      double A = res.amplitude, u = u0, sg = fwhm / 2.3548, b = bg;
      gaussian_fit(s, lo, hi, A, u, sg, b);
      res.u_px = u;
      if (std::isfinite(A) && A > 0) res.amplitude = A;
      break;
    }
    case PeakMethod::kMatchedFilter: {
      // Edge sharpness from the 25 % / 75 % crossings (erf edge: 1.349 sigma).
      const double l25 = crossing(s, p, -1, bg + 0.25 * res.amplitude, nullptr);
      const double l75 = crossing(s, p, -1, bg + 0.75 * res.amplitude, nullptr);
      const double r25 = crossing(s, p, +1, bg + 0.25 * res.amplitude, nullptr);
      const double r75 = crossing(s, p, +1, bg + 0.75 * res.amplitude, nullptr);
      const double edge_sigma = std::max(0.5, 0.5 * ((l75 - l25) + (r25 - r75)) / 1.349);
      Template tp{0.5 * fwhm, edge_sigma};
      if (fwhm < 2.5 * edge_sigma) tp = Template{0.0, std::max(0.5, fwhm / 2.3548)};
      res.u_px = matched_filter(s, u0, tp);
      if (!opt.profile_fit && opt.smear_px == 0) break;
      // The template's shape refined by the weighted profile fit (the told
      // smear as a second box): the efficient estimate of u.
      const double smear = std::abs(opt.smear_px);
      const double w0 = tp.half_w > 0 ? std::max(0.0, 2.0 * tp.half_w - smear) : 0.0;
      ProfileFit fit{res.u_px, 0, bg, w0, smear, tp.sigma};
      {
        double peak_frac = 0;
        for (int j = static_cast<int>(std::floor(res.u_px)) - 1;
             j <= static_cast<int>(std::floor(res.u_px)) + 2; ++j)
          peak_frac = std::max(
              peak_frac,
              detail::box_box_gauss_cumulative(j + 0.5 - res.u_px, w0, smear, tp.sigma) -
                  detail::box_box_gauss_cumulative(j - 0.5 - res.u_px, w0, smear, tp.sigma));
        fit.A = res.amplitude / std::max(peak_frac, 1e-6);
      }
      fit_profile(s, std::max(0, lo - kFlankPx), std::min(n - 1, hi + kFlankPx), noise,
                  opt.gain_e_per_adu, tp.half_w > 0, w0 + smear > kFreeSecondBoxEdges * tp.sigma,
                  fit);
      if (std::isfinite(fit.u) && std::abs(fit.u - res.u_px) < 2.0) res.u_px = fit.u;
      break;
    }
  }
  if (!std::isfinite(res.u_px) || res.u_px < lo - 1 || res.u_px > hi + 1) res.u_px = u0;

  // Other peaks: blocks (or their parts) outside the chosen support.
  const double second_level = bg0 + std::max(opt.detect_snr * noise, opt.second_peak_fraction * a0);
  int second = -1, runs = 0;
  bool in_run = false;
  for (int b = 0; b < nb; ++b) {
    const int b0 = b * kBlock, b1 = b0 + kBlock - 1;
    float mx = bmax[static_cast<std::size_t>(b)];
    int arg = -1;
    if (b1 >= lo - kFlankPx && b0 <= hi + kFlankPx) {  // overlaps the support: scan outside it
      mx = -std::numeric_limits<float>::infinity();
      for (int j = b0; j <= b1; ++j)
        if ((j < lo - kFlankPx || j > hi + kFlankPx) && s[static_cast<std::size_t>(j)] > mx)
          mx = s[static_cast<std::size_t>(j)], arg = j;
    }
    const bool above = mx > second_level;
    if (above && !in_run) ++runs;
    in_run = above;
    if (above && (second < 0 || mx > s[static_cast<std::size_t>(second)])) {
      if (arg < 0) {
        arg = b0;
        for (int j = b0; j <= b1; ++j)
          if (s[static_cast<std::size_t>(j)] > s[static_cast<std::size_t>(arg)]) arg = j;
      }
      second = arg;
    }
  }
  res.n_candidates = 1 + runs;
  if (second >= 0) {
    res.second_u_px = second;
    res.second_amplitude = s[static_cast<std::size_t>(second)] - bg0;
  }

  int saturated = 0;
  for (int j = std::max(0, static_cast<int>(xl)); j <= std::min(n - 1, static_cast<int>(xr) + 1);
       ++j)
    if (s[static_cast<std::size_t>(j)] >= opt.saturation_adu) ++saturated;

  if (clipped)
    res.status = PeakStatus::kClipped;
  else if (saturated >= 2)
    res.status = PeakStatus::kSaturated;
  else if (fwhm > opt.max_width_px)
    res.status = PeakStatus::kTooWide;
  else if (runs > 0)
    res.status = PeakStatus::kMultiple;
  else if (res.snr < opt.min_snr)
    res.status = PeakStatus::kTooDim;
  else if (std::abs(opt.smear_px) > opt.max_smear_px)
    res.status = PeakStatus::kSmeared;
  else
    res.status = PeakStatus::kOk;
  return res;
}

}  // namespace

Result<PeakResult> process_line(std::span<const std::uint16_t> raw, const CcdGeometry& ccd,
                                std::span<const std::int32_t> dark, const PeakOptions& options,
                                LineScratch& scratch) {
  const auto ref = check_and_reference(raw, ccd, dark);
  if (!ref) return fail(ref.error());
  const int n = ccd.effective_pixels;
  if (scratch.signal.size() != static_cast<std::size_t>(n) ||
      scratch.work.size() < static_cast<std::size_t>(n + kBlockPad))
    return fail(size_error("line scratch", scratch.signal.size(), n));
  const std::uint16_t* r = raw.data() + ccd.leading_elements;
  std::int32_t* w = scratch.work.data();
  float* out = scratch.signal.data();
  const int whole = n / kBlock * kBlock;
  const float ref_v = *ref;
  for (int b = 0; b < whole; b += kBlock)
    convert_block(r + b, dark.empty() ? nullptr : dark.data() + b, w + b, out + b, ref_v);
  for (int j = whole; j < n; ++j) {
    w[j] =
        -static_cast<std::int32_t>(r[j]) - (dark.empty() ? 0 : dark[static_cast<std::size_t>(j)]);
    out[j] = *ref + static_cast<float>(w[j]);
  }
  w[n] = w[n - 1];
  Blocks bl;
  blocks_from_int(w, n, *ref, bl);
  PeakOptions opt = options;
  if (options.saturation_raw_adu >= 0)
    opt.saturation_adu = std::min(opt.saturation_adu, *ref - opt.saturation_raw_adu);
  return find_peak_in(scratch.signal, bl, opt);
}

double position_crb_px(std::span<const double> light, std::span<const double> dlight,
                       double background_e, const Tcd1304Electronics& e) {
  // Fisher information of (u, scale, background) under Gaussian noise of
  // variance v_j: sum_j grad mu_j grad mu_j^T / v_j.
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  for (std::size_t j = 0; j < light.size(); ++j) {
    const double v = pixel_variance_e2(light[j] + background_e, e);
    const Eigen::Vector3d g(dlight[j], light[j], 1.0);
    F += g * g.transpose() / v;
  }
  const Eigen::Matrix3d C = F.inverse();
  return std::sqrt(C(0, 0));
}

double position_crb_px(const LineImage& image, const CcdGeometry& ccd, const RenderConditions& c,
                       const Tcd1304Electronics& e) {
  const auto n = static_cast<std::size_t>(ccd.effective_pixels);
  constexpr double kH = 1e-3;  // px; central difference error ~ h^2
  std::vector<double> light(n, 0.0), plus(n, 0.0), minus(n, 0.0), d(n);
  add_line_profile_e(image, light);
  LineImage shifted = image;
  shifted.u_px = image.u_px + kH;
  add_line_profile_e(shifted, plus);
  shifted.u_px = image.u_px - kH;
  add_line_profile_e(shifted, minus);
  for (std::size_t j = 0; j < n; ++j) d[j] = (plus[j] - minus[j]) / (2 * kH);
  const double background =
      c.ambient_e_per_px_per_s * c.integration_s + e.dark_current_e_per_s * c.integration_s;
  return position_crb_px(light, d, background, e);
}

ExposureAdvice suggest_integration(const PeakResult& trial, double t, const ExposureOptions& o) {
  ExposureAdvice a;
  double k = o.step_when_unmeasurable;
  if (trial.status == PeakStatus::kSaturated) {
    k = 1.0 / o.step_when_unmeasurable;
  } else if (trial.status != PeakStatus::kNone && trial.amplitude > 0) {
    k = o.target_fraction * o.full_scale_adu / (trial.amplitude + std::max(0.0, trial.background));
    a.from_measurement = true;
  }
  a.integration_s = std::clamp(t * k, o.min_s, o.max_s);
  return a;
}

}  // namespace ypsrig::solver

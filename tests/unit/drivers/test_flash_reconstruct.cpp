// End to end on the simulated rig of fixtures/rigs/sim.yaml: at a few stage
// poses, flash every LED the sensor sees, find its line image on each unit
// (solver/line_peaks.hpp), reconstruct the LED in the body frame with the
// AS-BUILT sensor, and compare with the world's truth. The errors must be
// what the solver predicts from the image noise: the covariance of each
// reconstruction is propagated from the Cramér–Rao bound of each line's
// position (position_crb_px), and the normalised errors must look like
// draws from it.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "ypsrig/rig/config/rig_file.hpp"
#include "ypsrig/rig/rig_factory.hpp"
#include "ypsrig/solver/line_peaks.hpp"
#include "ypsrig/solver/line_render.hpp"
#include "ypsrig/solver/reconstruction.hpp"

namespace ypsrig::drivers {
namespace {

using namespace std::chrono_literals;
using solver::deg2rad;
using solver::Mat3;
using solver::Vec3;

const std::string kRig = std::string(YPSRIG_SOURCE_DIR) + "/fixtures/rigs/sim.yaml";
constexpr auto kIntegration = 5ms;
constexpr auto kTimeout = 1s;

// Squared Mahalanobis distances of 3-D errors follow chi^2(3) (mean 3). With
// ~60 samples the sample mean has a standard error of sqrt(6/60) ~ 0.32; the
// band [1.5, 5] leaves > 4 standard errors below and ~6 above, where a
// matched filter slightly above its bound (the line tests allow 1.3x in
// sigma, i.e. 1.7x in d^2 -> mean 5.1, just outside) must still pass.
constexpr double kMinMeanD2 = 1.5;
constexpr double kMaxMeanD2 = 5.0;
// No single reconstruction beyond the chi^2(3) 1 - 1e-6 quantile (~30.7):
// an outlier means a wrong peak or a geometry mismatch, not noise.
constexpr double kMaxD2 = 30.7;
// The nominal sensor must be clearly wrong: 10x the largest mean we accept.
constexpr double kMinNominalD2 = 10 * kMaxMeanD2;

struct Flash {
  Vec3 error_mm;
  double d2 = 0;
  Vec3 sigma_mm;          // predicted standard deviations per axis
  double d2_nominal = 0;  // the same readings reconstructed with the NOMINAL sensor  // predicted
                          // standard deviations per axis
};

class FlashAndReconstruct : public ::testing::Test {
 protected:
  void SetUp() override {
    rig = rig::load_rig_file(kRig);
    dev = rig::build_rig(rig);
    for (Device* d :
         std::initializer_list<Device*>{dev.stage.get(), dev.leds.get(), dev.ccd.get()}) {
      ASSERT_TRUE(d->configure()) << d->name();
      ASSERT_TRUE(d->activate()) << d->name();
    }
    ASSERT_TRUE(dev.ccd->set_integration_time(kIntegration));
    ASSERT_TRUE(dev.stage->home());
    ASSERT_TRUE(wait_until_settled(*dev.stage, *dev.clock, 60s));
  }

  // The noise of one reading that the line processing can reach (CRB), mm.
  double predicted_sigma_y_mm(std::size_t unit, const Vec3& p_body) const {
    const auto& cfg = dev.world->config();
    solver::RenderConditions rc;
    rc.integration_s = std::chrono::duration<double>(kIntegration).count();
    rc.ambient_e_per_px_per_s = cfg.optics.ambient_e_per_px_per_s;
    rc.optics = cfg.optics.lens;
    const solver::LineEmitter led{p_body, cfg.optics.led_intensity_e_per_s,
                                  cfg.optics.led_diameter_mm};
    const auto img =
        solver::line_image(cfg.sensor_as_built.units[unit], cfg.sensor_as_built.ccd, led, rc);
    const double crb_px =
        solver::position_crb_px(*img, cfg.sensor_as_built.ccd, rc, cfg.optics.electronics);
    return crb_px * cfg.sensor_as_built.ccd.pitch_mm;
  }

  std::vector<Flash> flash_all_at(const StagePose& q) {
    std::vector<Flash> out;
    EXPECT_TRUE(dev.stage->move_to(q));
    auto st = wait_until_settled(*dev.stage, *dev.clock, 60s);
    EXPECT_TRUE(st) << st.error().describe();
    const solver::Sensor& as_built = dev.world->config().sensor_as_built;
    const auto& ccd = as_built.ccd;
    solver::LineScratch scratch(ccd);
    for (std::size_t k = 0; k < dev.leds->size(); ++k) {
      const Vec3 truth = dev.world->true_led_in_body(k);
      if (!as_built.visible_on_all(truth)) continue;
      EXPECT_TRUE(dev.leds->set_only(k));
      auto set = dev.ccd->capture(kTimeout);
      EXPECT_TRUE(set) << set.error().describe();
      if (!set) continue;
      std::vector<std::optional<double>> y(as_built.size());
      Eigen::Matrix3d sigma_y = Eigen::Matrix3d::Zero();
      bool all_ok = true;
      for (std::size_t u = 0; u < as_built.size(); ++u) {
        // No dark line: the matched filter ignores the uniform ambient and
        // dark signal, and the dark non-uniformity (~1 e-) is far below the
        // read noise (60 e-).
        auto peak = solver::process_line(set->lines[u], ccd, {}, solver::PeakOptions{}, scratch);
        EXPECT_TRUE(peak);
        if (!peak || peak->status != solver::PeakStatus::kOk) {
          ADD_FAILURE() << dev.leds->led_names()[k] << " unit " << u + 1 << ": "
                        << (peak ? solver::to_string(peak->status) : "error");
          all_ok = false;
          continue;
        }
        y[u] = ccd.y_from_u(peak->u_px);
        sigma_y(u, u) = predicted_sigma_y_mm(u, truth);
      }
      if (!all_ok) continue;
      const auto rec = solver::reconstruct(as_built, y);
      const auto nominal = solver::reconstruct(rig.sensor, y);
      EXPECT_EQ(rec.status, solver::ReconstructionStatus::kOk) << dev.leds->led_names()[k];
      // Covariance from the per-unit noise: C = J^-1 S^2 J^-T (three units, exact).
      const Eigen::MatrixXd J = solver::image_jacobian(as_built, rec.p_body);
      const Mat3 Jinv = J.topRows<3>().inverse();
      const Mat3 C = Jinv * sigma_y * sigma_y * Jinv.transpose();
      Flash f;
      f.error_mm = rec.p_body - truth;
      f.d2 = f.error_mm.dot(C.ldlt().solve(f.error_mm));
      f.sigma_mm = C.diagonal().cwiseSqrt();
      const Vec3 e_nominal = nominal.p_body - truth;
      f.d2_nominal = e_nominal.dot(C.ldlt().solve(e_nominal));
      out.push_back(f);
    }
    EXPECT_TRUE(dev.leds->all_off());
    return out;
  }

  rig::RigDescription rig;
  rig::RigDevices dev;
};

TEST_F(FlashAndReconstruct, LedsMatchTheWorldWithinThePredictedNoise) {
  const std::vector<StagePose> poses = {
      {0, 0, 0, 0, 0, 0},
      {150, -100, 100, deg2rad(45), 0, 0},
      {-250, 200, 200, deg2rad(-120), 0, 0},
      {280, 260, 50, deg2rad(170), 0, 0},
      {-120, -280, 150, deg2rad(90), 0, 0},
      {60, 40, 180, deg2rad(-30), 0, 0},
      {-290, -10, 20, deg2rad(10), 0, 0},
      {210, -230, 120, deg2rad(-75), 0, 0},
  };
  std::vector<Flash> all;
  for (const StagePose& q : poses) {
    const auto f = flash_all_at(q);
    EXPECT_GE(f.size(), 3u) << "at " << describe(q, dev.stage->axes());
    all.insert(all.end(), f.begin(), f.end());
  }
  ASSERT_GE(all.size(), 20u);
  double sum_d2 = 0, max_d2 = 0, sum_d2_nominal = 0;
  Vec3 rms = Vec3::Zero(), sigma = Vec3::Zero();
  for (const Flash& f : all) {
    sum_d2 += f.d2;
    sum_d2_nominal += f.d2_nominal;
    max_d2 = std::max(max_d2, f.d2);
    rms += f.error_mm.cwiseAbs2();
    sigma += f.sigma_mm.cwiseAbs2();
  }
  const double n = static_cast<double>(all.size());
  rms = (rms / n).cwiseSqrt();
  sigma = (sigma / n).cwiseSqrt();
  std::cout << all.size() << " reconstructions: mean d2 " << sum_d2 / n << " (chi2(3): 3), max d2 "
            << max_d2 << "; rms error x/y/z " << rms.transpose() << " mm, predicted "
            << sigma.transpose() << " mm\n";
  EXPECT_GT(sum_d2 / n, kMinMeanD2);
  EXPECT_LT(sum_d2 / n, kMaxMeanD2);
  EXPECT_LT(max_d2, kMaxD2);
  // Control: the assembly errors of sim.yaml are far above the noise, so the
  // comparison above is only passed by the as-built sensor.
  std::cout << "with the nominal sensor: mean d2 " << sum_d2_nominal / n << "\n";
  EXPECT_GT(sum_d2_nominal / n, kMinNominalD2);
}

}  // namespace
}  // namespace ypsrig::drivers

#include <gtest/gtest.h>

#include "ypsrig/solver/studies.hpp"

namespace ypsrig::solver {
namespace {

TEST(Studies, HeightStudyWithoutRoundingIsExact) {
  HeightStudyOptions opt;
  opt.rounding_mm = 0;
  opt.samples = 8;
  const auto pts = reconstruction_error_vs_height(paper_prototype_sensor(), opt);
  ASSERT_EQ(pts.size(), 8u);
  EXPECT_DOUBLE_EQ(pts.front().z_mm, 1000);
  EXPECT_DOUBLE_EQ(pts.back().z_mm, 8000);
  constexpr double kRoundOffMm = 1e-8;  // 3x3 solve at up to 8 m
  for (const auto& p : pts) {
    ASSERT_EQ(p.status, ReconstructionStatus::kOk);
    EXPECT_LT(p.error_mm.norm(), kRoundOffMm) << p.z_mm;
  }
}

TEST(Studies, HeightStudyErrorGrowsWithHeightAndMatchesTheBound) {
  // Noise 0.05 px plus the paper's 1 µm rounding; 400 draws per height give a
  // per-axis RMS with ~3.5 % standard error: 15 % is a 4-sigma margin.
  HeightStudyOptions opt;
  opt.samples = 4;
  opt.noise_sigma_mm = 0.0004;
  opt.trials = 400;
  const auto pts = reconstruction_error_vs_height(paper_prototype_sensor(), opt);
  constexpr double kRmsRatioTol = 0.15;  // 4 sigma of the RMS of 400 draws (above)
  for (std::size_t k = 0; k < pts.size(); ++k) {
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(pts[k].rms_error_mm(a) / pts[k].predicted_std_mm(a), 1.0, kRmsRatioTol)
          << "z " << pts[k].z_mm << " axis " << a;
    if (k > 0) {
      EXPECT_GT(pts[k].predicted_std_mm.z(), pts[k - 1].predicted_std_mm.z());
    }
    // Depth is the weak direction of a Y, as the paper's Fig. 7 shows.
    EXPECT_GT(pts[k].predicted_std_mm.z(), pts[k].predicted_std_mm.x());
  }
  // (549, 239) leaves unit 2's CCD below ~1.44 m and is seen again above it.
  EXPECT_FALSE(pts.front().visible_on_all);
  EXPECT_TRUE(pts.back().visible_on_all);
}

TEST(Studies, PaperFig7ClaimsUnderFourMetres) {
  // The paper: below 4000 mm, X and Y errors under 0.3 mm and Z under 2 mm
  // with readings kept to three decimals. Checked on the predicted std (the
  // rounding error is deterministic per height, its spread is what matters).
  HeightStudyOptions opt;
  opt.z_to_mm = 4000;
  opt.samples = 31;
  for (const auto& p : reconstruction_error_vs_height(paper_prototype_sensor(), opt)) {
    EXPECT_LT(p.predicted_std_mm.x(), 0.3) << p.z_mm;
    EXPECT_LT(p.predicted_std_mm.y(), 0.3) << p.z_mm;
    EXPECT_LT(p.predicted_std_mm.z(), 2.0) << p.z_mm;
  }
}

TEST(Studies, AttitudeStudySmallErrorsMatchTheFirstOrderPrediction) {
  // sigma = 1 mrad: second-order terms are ~1e-3 relative; 2000 draws of a
  // 3-dof error give an RMS with ~1.6 % standard error.
  AttitudeStudyOptions opt;
  opt.mean_rad = 0;
  opt.variance_rad2 = 1e-6;
  opt.trials = 2000;
  const AttitudeStudy s = attitude_error_influence(opt);
  ASSERT_EQ(s.trials.size(), 2000u);
  constexpr double kRmsRatioTol = 0.08;  // 5 sigma of the RMS of 2000 draws (above)
  EXPECT_NEAR(s.rms_norm_mm / s.predicted_rms_norm_mm, 1.0, kRmsRatioTol);
}

TEST(Studies, AttitudeStudyLargerVarianceGivesLargerError) {
  // The paper's two data sets (Fig. 8), same seed.
  AttitudeStudyOptions d1, d2;
  d2.variance_rad2 = 0.06;
  const AttitudeStudy s1 = attitude_error_influence(d1), s2 = attitude_error_influence(d2);
  EXPECT_GT(s2.rms_norm_mm, s1.rms_norm_mm);
  EXPECT_GT(s2.predicted_rms_norm_mm, s1.predicted_rms_norm_mm);
  // A zero-error attitude gives a zero position error.
  AttitudeStudyOptions none;
  none.mean_rad = 0;
  none.variance_rad2 = 0;
  none.trials = 3;
  EXPECT_LT(attitude_error_influence(none).max_norm_mm, 1e-9);
}

}  // namespace
}  // namespace ypsrig::solver

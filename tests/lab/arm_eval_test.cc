#include "rover_server/lab/arm_eval.h"

#include <string>

#include <gtest/gtest.h>

#include "rover_server/manipulation/manipulation_options.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {
namespace {

StereoRig TrueRig() {
  StatusOr<StereoRig> rig = MakeSimStereoRig(DefaultSimStereoOptions());
  EXPECT_TRUE(rig.ok());
  return *rig;
}

TEST(ArmEvalTest, StereoCalibrationRecoversTheRigFromRenderedChessboards) {
  const StereoRig truth = TrueRig();
  StatusOr<StereoCalibration> c = CalibrateStereoRig(truth, 1);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_GE(c->views, 10);
  EXPECT_LT(c->rms_px, 0.3);
  EXPECT_NEAR(c->rig.left.fx(), truth.left.fx(), 0.01 * truth.left.fx());
  EXPECT_LT((c->rig.T_right_left_m - truth.T_right_left_m).norm(), 0.003);
}

TEST(ArmEvalTest, TriangulatesAPairOfPixelsToTheRoverFramePointBehindThem) {
  const StereoRig truth = TrueRig();
  const OperatorStereoLocator locator(truth, truth);
  const Eigen::Vector3d p_rover(0.62, 0.05, 0.02);
  const Eigen::Vector3d in_left = truth.T_rover_leftcam.inverse() * p_rover;
  const Eigen::Vector3d in_right = truth.T_rover_rightcam().inverse() * p_rover;
  StatusOr<Eigen::Vector3d> back = locator.Triangulate(truth.left.Project(in_left), truth.right.Project(in_right));
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_LT((*back - p_rover).norm(), 1e-5);
}

TEST(ArmEvalTest, SmallRunCalibratesLocatesAndReportsEveryRoutine) {
  ArmEvalOptions o;
  o.trials = 3;
  o.seed = 5;
  o.manipulation = ResolveManipulationOptions({});
  StatusOr<ArmEvalReport> r = RunArmEval(o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->routines.size(), 5u);
  int successes = 0;
  for (const auto& [name, s] : r->routines) {
    EXPECT_EQ(s.trials, 3) << name;
    successes += s.successes;
    if (s.successes > 0) {
      EXPECT_GT(s.mean_duration_s(), 5.0) << name;
    }
  }
  EXPECT_GE(successes, 12);  // of 15: the full evaluation is what measures the rates
  EXPECT_LT(r->hand_eye_error_m, 0.005);
  EXPECT_LT(r->hand_eye_error_deg, 1.0);
  EXPECT_LT(r->locate_error_median_m, 0.01);
  // The force-adaptive trench digs more per minute than the fixed pattern at equal peak strain
  // (the baseline is the deepest constant bite that loads the links no more than the adaptive
  // trench did). Required: a ratio over 1; this run measured 1.25 (2.5 cm bites, 207 against
  // 187 microstrain), pinned at 1.1 so that a loss of most of the gain fails. The full evaluation
  // (docs/manipulation.md) is what measures the rate.
  EXPECT_LE(r->trench_fixed_peak_microstrain, r->trench_adaptive_peak_microstrain);
  EXPECT_GT(r->trench_volume_ratio_vs_fixed, 1.0);  // the requirement
  EXPECT_GT(r->trench_volume_ratio_vs_fixed, 1.1);  // regression pin: this run's 1.25 less a margin
  const std::string json = ArmEvalJson(*r);
  for (const char* key : {"\"routines\"", "\"acquire\"", "\"image\"", "\"abrade\"", "\"deploy\"", "\"trench\"",
                          "\"success_rate\"", "\"mean_duration_s\"", "\"trench_volume_ratio_vs_fixed\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
}

TEST(ArmEvalTest, TrialsRunWithoutAScreenedDrawAreCountedAndReported) {
  ArmEvalOptions o;
  o.trials = 2;
  o.seed = 5;
  o.routines = {"image"};
  o.max_draws = 0;  // no draw is screened: every trial runs unscreened
  o.manipulation = ResolveManipulationOptions({});
  StatusOr<ArmEvalReport> r = RunArmEval(o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->routines.at("image").unscreened_draws, 2);
  EXPECT_NE(ArmEvalJson(*r).find("\"unscreened_draws\": 2"), std::string::npos) << ArmEvalJson(*r);
  EXPECT_NE(ArmEvalText(*r).find("2 trial(s) found no reachable sample in 0 draws and ran unscreened"), std::string::npos)
      << ArmEvalText(*r);
}

}  // namespace
}  // namespace rover

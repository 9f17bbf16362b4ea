#include "rover_server/manipulation/routines.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/manipulation/arm_test_yard.h"

namespace rover {
namespace {

using testing::ArmYard;
using testing::FlatYard;
using testing::kRoverX;
using testing::kRoverY;

// A 4 cm sample 0.62 m ahead, a little to the left.
std::unique_ptr<SimWorld> OneSample(double softness = 0.4, double x = 0.62, double y = 0.05, double radius = 0.02) {
  return FlatYard(softness, {{x, y, radius, 0.7 * radius, 0.2 * 0.7 * radius, true}});
}

TEST(AcquireTest, PicksTheSampleUpAndCachesIt) {
  ArmYard yard(OneSample());
  const std::uint32_t id = yard.world->rocks()[0].id;
  const RoutineOutcome out = AcquireAndCache(*yard.controller, yard.SeenTarget(id), {});
  ASSERT_TRUE(out.status.ok()) << out.status.message;
  ASSERT_EQ(yard.arm->cache().sample_ids().size(), 1u);
  EXPECT_EQ(yard.arm->cache().sample_ids()[0], id);
  EXPECT_EQ(yard.world->FindRock(id), nullptr);
  EXPECT_GT(out.result.cache_fill_fraction(), 0.0);
  EXPECT_EQ(yard.controller->cache().sample_ids(), std::vector<std::uint32_t>{id});
  EXPECT_GT(out.result.duration_s(), 10.0);
  // Stowed at the end.
  const MicroArmJoints q = yard.controller->JointsRad(), stow = yard.controller->StowJoints();
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(q[j], stow[j], 1e-6);
}

TEST(AcquireTest, ReportsProgressAndStopsWhenCancelled) {
  ArmYard yard(OneSample());
  ASSERT_TRUE(yard.controller->Home({}).ok());
  const std::uint32_t id = yard.world->rocks()[0].id;
  std::vector<double> progress;
  RoutineControl control;
  control.progress = [&](double f) { progress.push_back(f); };
  // Stop once it is on its way to the cache.
  control.cancelled = [&] { return !progress.empty() && progress.back() >= 0.6; };
  const RoutineOutcome out = AcquireAndCache(*yard.controller, yard.SeenTarget(id), control);
  EXPECT_EQ(out.status.kind, ArmErrorKind::kStopped) << out.status.message;
  ASSERT_GE(progress.size(), 2u);
  EXPECT_TRUE(std::is_sorted(progress.begin(), progress.end()));
  EXPECT_TRUE(yard.arm->cache().sample_ids().empty());
}

TEST(AcquireTest, RefusesASampleTheCacheHasNoRoomFor) {
  proto::ManipulationOptions o = DefaultManipulationOptions();
  o.mutable_cache()->set_volume_m3(3e-6);  // 3 cm^3: not even a 2 cm pebble
  ArmYard yard(OneSample(), o);
  ASSERT_TRUE(yard.controller->Home({}).ok());
  const std::uint32_t id = yard.world->rocks()[0].id;
  const JointAngles before = yard.arm->TrueJoints();
  const RoutineOutcome out = AcquireAndCache(*yard.controller, yard.SeenTarget(id), {});
  EXPECT_EQ(out.status.kind, ArmErrorKind::kRefused);
  EXPECT_NE(out.status.message.find("no room"), std::string::npos) << out.status.message;
  EXPECT_EQ(yard.arm->TrueJoints(), before);
  EXPECT_NE(yard.world->FindRock(id), nullptr);
}

TEST(AcquireTest, PutsBackASampleTooBigForWhatIsLeft) {
  proto::ManipulationOptions o = DefaultManipulationOptions();
  o.mutable_cache()->set_volume_m3(20e-6);  // room for a 2 cm pebble, not for this 5 cm rock
  ArmYard yard(OneSample(0.4, 0.62, 0.05, 0.025), o);
  const std::uint32_t id = yard.world->rocks()[0].id;
  const RoutineOutcome out = AcquireAndCache(*yard.controller, yard.SeenTarget(id), {});
  EXPECT_EQ(out.status.kind, ArmErrorKind::kRefused) << out.status.message;
  EXPECT_NE(out.status.message.find("put back"), std::string::npos) << out.status.message;
  EXPECT_TRUE(yard.arm->cache().sample_ids().empty());
  EXPECT_FALSE(yard.arm->HeldSampleId().has_value());
}

TEST(RoutineCheckTest, RefusesTargetsUnderTheBodyAndOutOfReach) {
  ArmYard yard(FlatYard(0.4));
  RoutineTarget under;
  under.p_rover_m = {0.1, 0.0, 0.02};
  for (const ArmStatus& s : {CheckAcquire(*yard.controller, under), CheckImage(*yard.controller, under),
                             CheckAbrade(*yard.controller, under), CheckDeploy(*yard.controller, under)}) {
    EXPECT_EQ(s.kind, ArmErrorKind::kRefused);
    EXPECT_NE(s.message.find("under the rover"), std::string::npos) << s.message;
  }
  RoutineTarget far;
  far.p_rover_m = {1.3, 0.0, 0.02};
  for (const ArmStatus& s : {CheckAcquire(*yard.controller, far), CheckImage(*yard.controller, far),
                             CheckAbrade(*yard.controller, far)}) {
    EXPECT_EQ(s.kind, ArmErrorKind::kUnreachable) << s.message;
  }
  RoutineTarget nan;
  nan.p_rover_m = {NAN, 0.0, 0.0};
  EXPECT_EQ(CheckImage(*yard.controller, nan).kind, ArmErrorKind::kRefused);
  TrenchRequest trench{0.7, 0.0, 0.5, 0.03, true};
  EXPECT_EQ(CheckTrench(*yard.controller, trench).kind, ArmErrorKind::kRefused);  // longer than 0.25 m
  trench = {0.7, 0.0, 0.15, 0.03, true};
  EXPECT_TRUE(CheckTrench(*yard.controller, trench).ok()) << CheckTrench(*yard.controller, trench).message;
}

// The simulator tints rock bluer than soil (blue over red 0.80 against 0.55): a pixel past the
// midway ratio shows rock.
bool ShowsRock(const cv::Vec3b& bgr) { return bgr[2] > 8 && bgr[0] > 0.675 * bgr[2]; }

double RockShare(const cv::Mat& bgr, const cv::Rect& area) {
  int rock = 0;
  for (int r = area.y; r < area.y + area.height; ++r) {
    for (int c = area.x; c < area.x + area.width; ++c) rock += ShowsRock(bgr.at<cv::Vec3b>(r, c));
  }
  return static_cast<double>(rock) / area.area();
}

TEST(ImageTest, BringsBackACloseUpOfTheSample) {
  ArmYard yard(OneSample());
  const std::uint32_t id = yard.world->rocks()[0].id;
  const RoutineOutcome out = ImageSample(*yard.controller, yard.SeenTarget(id), {});
  ASSERT_TRUE(out.status.ok()) << out.status.message;
  ASSERT_EQ(out.micro_image.rows, 128);
  ASSERT_EQ(out.micro_image.cols, 128);
  cv::Mat decoded = cv::imdecode(std::vector<unsigned char>(out.result.micro_image_png().begin(),
                                                            out.result.micro_image_png().end()),
                                 cv::IMREAD_COLOR);
  ASSERT_FALSE(decoded.empty()) << "the result's PNG does not decode";
  EXPECT_EQ(cv::norm(decoded, out.micro_image, cv::NORM_INF), 0.0) << "the PNG is not the close-up";
  // Against the truth: the close-up is centred on the rock (the routine reports where it looked,
  // within a few millimetres of the rock's true centre) and shows the rock where the rock is: its
  // middle all rock, and as much of the 4 cm field rock as the rock's true footprint covers there.
  const RockModel& rock = *yard.world->FindRock(id);
  const auto& t = out.result.target_rover_m();
  const Eigen::Vector3d looked_world = yard.T_world_rover() * Eigen::Vector3d(t.x_m(), t.y_m(), t.z_m());
  EXPECT_LT((looked_world - rock.center_m).head<2>().norm(), 0.004);
  const int n = out.micro_image.rows;
  EXPECT_GT(RockShare(out.micro_image, cv::Rect(n / 2 - 8, n / 2 - 8, 16, 16)), 0.95);
  constexpr double kFieldM = 0.04;
  int footprint = 0;
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      std::uint32_t hit = 0;
      const double x = rock.center_m.x() + ((c + 0.5) / n - 0.5) * kFieldM;
      const double y = rock.center_m.y() + ((r + 0.5) / n - 0.5) * kFieldM;
      yard.world->SurfaceHeight(x, y, &hit);
      footprint += hit == id;
    }
  }
  const double truth_share = static_cast<double>(footprint) / (n * n);
  ASSERT_GT(truth_share, 0.3);
  ASSERT_LT(truth_share, 0.95);  // the field shows soil round the rock too
  EXPECT_NEAR(RockShare(out.micro_image, cv::Rect(0, 0, n, n)), truth_share, 0.1);
}

TEST(ImageTest, FindsNoRockOnBareSoilAndSaysSo) {
  // A target 15 cm beside the sample: the close-up shows soil only, and the routine fails rather
  // than bring back a picture of soil as the sample's.
  ArmYard yard(OneSample());
  RoutineTarget soil;
  soil.p_rover_m = yard.ToRover({kRoverX + 0.62, kRoverY - 0.10, yard.world->GroundHeight(kRoverX + 0.62, kRoverY - 0.10)});
  const RoutineOutcome out = ImageSample(*yard.controller, soil, {});
  EXPECT_FALSE(out.status.ok());
  EXPECT_NE(out.status.message.find("no rock"), std::string::npos) << out.status.message;
}

TEST(AbradeTest, HoldsTheAbraderOnTheRockInsideTheForceBand) {
  ArmYard yard(OneSample(0.4, 0.62, 0.05, 0.025));
  const std::uint32_t id = yard.world->rocks()[0].id;
  const RoutineOutcome out = AbradeSample(*yard.controller, yard.SeenTarget(id), {});
  ASSERT_TRUE(out.status.ok()) << out.status.message;
  EXPECT_EQ(yard.arm->AbradedRockIds(), std::vector<std::uint32_t>{id});
  const auto& band = yard.controller->options().abrade();
  EXPECT_GE(out.result.force_n(), band.force_min_n());
  EXPECT_LE(out.result.force_n(), band.force_max_n());
  EXPECT_FALSE(yard.arm->abrader_on());
  EXPECT_GE(out.result.duration_s(), band.hold_s());
}

TEST(DeployTest, PutsTheInstrumentOnTheSampleWithAnIdealDrive) {
  proto::ManipulationOptions o = DefaultManipulationOptions();
  o.mutable_deploy()->set_nominal_slip(0.0);  // the ideal drive does not slip; without cameras it is all we know
  ArmYard yard(OneSample(0.4, 0.75, 0.08, 0.025), o);
  const std::uint32_t id = yard.world->rocks()[0].id;
  const RoutineOutcome out = DeployInstrument(*yard.controller, yard.SeenTarget(id), nullptr, {});
  ASSERT_TRUE(out.status.ok()) << out.status.message;
  ASSERT_FALSE(yard.recording_tray->touched.empty());
  EXPECT_EQ(yard.recording_tray->touched.back(), id);
  EXPECT_NEAR(yard.tray->AngleRad(), 0.0, 1e-9);  // stowed again
}

TEST(TrenchTest, DigsToTheDepthAskedWithTheStrainUnderItsLimit) {
  ArmYard yard(FlatYard(0.5));
  TrenchRequest r{0.72, 0.0, 0.15, 0.03, true};
  const RoutineOutcome out = DigTrench(*yard.controller, r, {});
  ASSERT_TRUE(out.status.ok()) << out.status.message;
  EXPECT_LE(out.result.peak_microstrain(), yard.controller->options().strain().limit_microstrain());
  EXPECT_GT(yard.arm->ExcavatedVolumeM3(), 0.6 * 0.15 * 0.04 * 0.03);
  EXPECT_GE(out.result.trench_depth_m(), 0.03 - 0.003);
}

TEST(TrenchTest, StrainOverTheLimitStopsTheTrenchAndLiftsTheScoop) {
  proto::ManipulationOptions o = DefaultManipulationOptions();
  o.mutable_strain()->set_limit_microstrain(30.0);  // far below what a 3 cm trench raises
  o.mutable_trench()->set_adaptive(false);
  ArmYard yard(FlatYard(0.1), o);
  TrenchRequest r{0.72, 0.0, 0.15, 0.04, false};
  const RoutineOutcome out = DigTrench(*yard.controller, r, {});
  EXPECT_EQ(out.status.kind, ArmErrorKind::kStrain) << out.status.message;
  EXPECT_NE(out.status.message.find("limit"), std::string::npos);
  // Lifted out of the soil and stowed: the gauges are quiet again.
  const std::array<double, 2> s = yard.arm->ReadMicrostrain();
  EXPECT_LT(std::max(std::abs(s[0]), std::abs(s[1])), 5.0);
  EXPECT_GT(yard.controller->ToolInRover(ArmTool::kGripperScoop).position_m.z(), 0.1);
}

}  // namespace
}  // namespace rover

#include "rover_server/sim/sim_arm.h"

#include <chrono>
#include <cmath>
#include <future>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "common/kinematics/micro_arm_ik.h"
#include "rover_server/sim/sim_drive.h"
#include "tests/support/flat_arm_yard.h"

namespace rover {
namespace {

using testing::FlatYard;
using testing::kRoverX;
using testing::kRoverY;
using RockSpec = testing::YardRock;

// One rover standing still with its arm, on a world of its own.
struct Rig {
  explicit Rig(std::unique_ptr<SimWorld> w, proto::SimArmOptions o = DefaultSimArmOptions(),
               double real_time_factor = 0.0)
      : world(std::move(w)), clock(real_time_factor), options(o) {
    const Eigen::Isometry3d pose = RoverPoseOnGround(*world, {kRoverX, kRoverY, 0.0});
    arm = std::make_unique<SimArm>(world.get(), &clock, [pose] { return pose; }, options);
  }
  // Moves to true joint angles, as a homed arm would (encoder = true + offset).
  ArmMotionResult MoveTrue(const JointAngles& q) {
    JointAngles e = q;
    const JointAngles off = arm->EncoderOffsetsRad();
    for (int i = 0; i < kArmJoints; ++i) e[i] += off[i];
    return arm->MoveTo(e);
  }
  // Scoop-down joint angles putting the (closed) scoop tip at rover-frame (x, 0, z); a small
  // Newton solve on theta2 and theta3 with theta4 = 90 deg - theta2 - theta3. Test-only IK.
  JointAngles ScoopDownAt(double x_rover, double z_rover, double theta5 = 0.0) const {
    const Eigen::Isometry3d T_rover_arm0 = arm->T_rover_arm0();
    auto tip = [&](double t2, double t3) {
      const JointAngles q{kPi / 2, t2, t3, kPi / 2 - t2 - t3, 0.0};
      return Eigen::Vector3d(T_rover_arm0 * arm->kinematics().Tool(ArmTool::kGripperScoop, q).position_m);
    };
    double t2 = 0.3, t3 = 1.5;
    for (int it = 0; it < 60; ++it) {
      const Eigen::Vector3d p = tip(t2, t3);
      const Eigen::Vector2d err(p.x() - x_rover, p.z() - z_rover);
      if (err.norm() < 1e-10) break;
      constexpr double kH = 1e-7;
      const Eigen::Vector3d p2 = tip(t2 + kH, t3), p3 = tip(t2, t3 + kH);
      Eigen::Matrix2d j;
      j << (p2.x() - p.x()) / kH, (p3.x() - p.x()) / kH, (p2.z() - p.z()) / kH, (p3.z() - p.z()) / kH;
      const Eigen::Vector2d step = j.colPivHouseholderQr().solve(err);
      t2 -= step.x();
      t3 -= step.y();
    }
    return {kPi / 2, t2, t3, kPi / 2 - t2 - t3, theta5};
  }
  Eigen::Vector3d TipInRover(ArmTool tool) const {
    return RoverPoseOnGround(*world, {kRoverX, kRoverY, 0.0}).inverse() * arm->ToolInWorld(tool).position_m;
  }
  std::array<double, 2> MeanStrain(int n = 40) const {
    std::array<double, 2> sum{};
    for (int i = 0; i < n; ++i) {
      const auto s = arm->ReadMicrostrain();
      sum[0] += s[0] / n;
      sum[1] += s[1] / n;
    }
    return sum;
  }

  std::unique_ptr<SimWorld> world;
  SimClock clock;
  proto::SimArmOptions options;
  std::unique_ptr<SimArm> arm;
};

// Lowers the scoop into fresh soil at x = 0.70 m ahead of the rover centre, `depth_m` down, and
// pulls it 15 cm towards the rover in 1.5 cm increments: a trench stroke.
struct Stroke {
  std::array<double, 2> microstrain{};
  double excavated_m3 = 0;
  std::string fault;
};
Stroke DigStroke(double softness, double depth_m) {
  Rig rig(FlatYard(softness));
  Stroke out;
  EXPECT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.03)).fault.empty());
  const ArmMotionResult down = rig.MoveTrue(rig.ScoopDownAt(0.70, -depth_m));
  out.fault = down.fault;
  for (int k = 1; k <= 10 && out.fault.empty(); ++k) {
    out.fault = rig.MoveTrue(rig.ScoopDownAt(0.70 - 0.015 * k, -depth_m)).fault;
  }
  out.microstrain = rig.MeanStrain();
  out.excavated_m3 = rig.arm->ExcavatedVolumeM3();
  return out;
}

TEST(SimArmTest, StartsAtHomeWithAnUnknownEncoderOffset) {
  Rig rig(FlatYard(0.3));
  const JointAngles enc = rig.arm->ReadJoints(), truth = rig.arm->TrueJoints();
  double largest = 0.0;
  for (int i = 0; i < kArmJoints; ++i) {
    EXPECT_NEAR(truth[i], DegToRad(rig.options.joints(i).home_deg()), 1e-12);
    largest = std::max(largest, std::abs(enc[i] - truth[i]));
  }
  EXPECT_GT(largest, DegToRad(1.0));  // the encoders alone would be wrong by more than homing's 1 deg
  for (bool on : rig.arm->ReadHomeSensors()) EXPECT_TRUE(on);
  // The scoop starts above the ground.
  EXPECT_GT(rig.TipInRover(ArmTool::kGripperScoop).z(), 0.05);
}

TEST(SimArmTest, SameSeedSameArmDifferentSeedDifferentArm) {
  proto::SimArmOptions o = DefaultSimArmOptions();
  Rig a(FlatYard(0.3), o), b(FlatYard(0.3), o);
  o.set_seed(2);
  Rig c(FlatYard(0.3), o);
  EXPECT_EQ(a.arm->EncoderOffsetsRad(), b.arm->EncoderOffsetsRad());
  EXPECT_NE(a.arm->EncoderOffsetsRad(), c.arm->EncoderOffsetsRad());
  EXPECT_EQ(a.arm->ReadMicrostrain(), b.arm->ReadMicrostrain());
}

TEST(SimArmTest, MovesAtTheSpeedLimitAndAdvancesTheClock) {
  Rig rig(FlatYard(0.3));
  JointAngles q = rig.arm->TrueJoints();
  q[0] += DegToRad(20.0);  // 20 deg at 4 deg/s
  q[3] += DegToRad(8.0);   // 2 s, in parallel
  const ArmMotionResult r = rig.MoveTrue(q);
  EXPECT_TRUE(r.fault.empty()) << r.fault;
  EXPECT_FALSE(r.stopped);
  EXPECT_NEAR(rig.clock.NowS(), 5.0, 1e-6);
  const JointAngles now = rig.arm->TrueJoints();
  for (int i = 0; i < kArmJoints; ++i) EXPECT_NEAR(now[i], q[i], 1e-9);
  const JointAngles enc = rig.arm->ReadJoints();
  for (int i = 0; i < kArmJoints; ++i) EXPECT_NEAR(r.reached[i], enc[i], 1e-12);
}

TEST(SimArmTest, JointLimitStopsTheJointAndSaysSo) {
  Rig rig(FlatYard(0.3));
  JointAngles q = rig.arm->TrueJoints();
  q[1] = DegToRad(-120.0);  // the shoulder's limit is -90
  const ArmMotionResult r = rig.MoveTrue(q);
  EXPECT_NE(r.fault.find("joint 2"), std::string::npos) << r.fault;
  EXPECT_NEAR(rig.arm->TrueJoints()[1], DegToRad(-90.0), 1e-9);
}

// Homing as a routine would do it with only the encoders and the IR sensor: sweep down out of
// the window, then up through it, and take the middle of the two edges as home.
double HomeEncoderAngle(Rig& rig, int joint) {
  constexpr double kStep = 0.001;  // rad, ~0.06 deg
  JointAngles e = rig.arm->ReadJoints();
  auto sensor = [&] { return rig.arm->ReadHomeSensors()[joint]; };
  for (int k = 0; k < 2000 && sensor(); ++k) {
    e[joint] -= kStep;
    rig.arm->MoveTo(e);
  }
  double rising = NAN, falling = NAN;
  bool was_on = sensor();
  for (int k = 0; k < 4000; ++k) {
    e[joint] += kStep;
    rig.arm->MoveTo(e);
    const bool on = sensor();
    if (on && !was_on) rising = rig.arm->ReadJoints()[joint];
    if (!on && was_on && !std::isnan(rising)) {
      falling = rig.arm->ReadJoints()[joint] - kStep;
      break;
    }
    was_on = on;
  }
  return 0.5 * (rising + falling);
}

TEST(SimArmTest, HomingFindsEveryJointWithinOneDegree) {
  double worst_deg = 0.0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    proto::SimArmOptions o = DefaultSimArmOptions();
    o.set_seed(seed);
    Rig rig(FlatYard(0.3), o);
    for (int j = 0; j < kArmJoints; ++j) {
      const double home_encoder = HomeEncoderAngle(rig, j);
      ASSERT_TRUE(std::isfinite(home_encoder)) << "seed " << seed << " joint " << j + 1;
      // The routine's calibration: encoder offset = home reading - nominal home angle.
      const double offset_estimate = home_encoder - DegToRad(o.joints(j).home_deg());
      const double error_deg = RadToDeg(std::abs(offset_estimate - rig.arm->EncoderOffsetsRad()[j]));
      worst_deg = std::max(worst_deg, error_deg);
      EXPECT_LT(error_deg, 1.0) << "seed " << seed << " joint " << j + 1;
    }
  }
  EXPECT_GT(worst_deg, 0.05);  // the sensors' placement error is there to be found
}

TEST(SimArmTest, StopFromAnotherThreadInterruptsAMove) {
  Rig rig(FlatYard(0.3), DefaultSimArmOptions(), 10.0);  // 10 simulated seconds per wall second
  JointAngles q = rig.arm->TrueJoints();
  q[0] = 0.0;  // 90 deg at 4 deg/s: 22.5 s simulated, 2.25 s of wall time if not stopped
  auto move = std::async(std::launch::async, [&] { return rig.MoveTrue(q); });
  for (int i = 0; i < 2000 && rig.clock.NowS() < 0.5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_GE(rig.clock.NowS(), 0.5);
  rig.arm->Stop();
  const ArmMotionResult r = move.get();
  EXPECT_TRUE(r.stopped);
  EXPECT_GT(rig.arm->TrueJoints()[0], DegToRad(1.0));
  // The next move runs normally.
  const ArmMotionResult next = rig.MoveTrue(rig.arm->TrueJoints());
  EXPECT_FALSE(next.stopped);
}

TEST(SimArmTest, StrainRisesWithScoopDepth) {
  std::vector<Stroke> strokes;
  for (double depth : {0.005, 0.01, 0.02, 0.03, 0.04}) {
    strokes.push_back(DigStroke(0.5, depth));
    EXPECT_TRUE(strokes.back().fault.empty()) << depth << ": " << strokes.back().fault;
  }
  for (std::size_t i = 1; i < strokes.size(); ++i) {
    SCOPED_TRACE("stroke " + std::to_string(i));
    EXPECT_GT(std::abs(strokes[i].microstrain[0]), std::abs(strokes[i - 1].microstrain[0]) + 5.0);
    EXPECT_GT(std::abs(strokes[i].microstrain[1]), std::abs(strokes[i - 1].microstrain[1]) + 2.0);
    EXPECT_GT(strokes[i].excavated_m3, strokes[i - 1].excavated_m3);
  }
  // A 15 cm x 4 cm stroke 3 cm deep moves about 180 cm^3 of soil.
  EXPECT_GT(strokes[3].excavated_m3, 120e-6);
  EXPECT_LT(strokes[3].excavated_m3, 260e-6);
  // Out of the soil the gauges read only noise.
  Rig idle(FlatYard(0.5));
  EXPECT_LT(std::abs(idle.MeanStrain()[0]), 1.0);
}

TEST(SimArmTest, StrainRisesWithSoilHardness) {
  const Stroke soft = DigStroke(0.9, 0.02), medium = DigStroke(0.5, 0.02), hard = DigStroke(0.1, 0.02);
  EXPECT_GT(std::abs(medium.microstrain[0]), std::abs(soft.microstrain[0]) + 5.0);
  EXPECT_GT(std::abs(hard.microstrain[0]), std::abs(medium.microstrain[0]) + 5.0);
}

TEST(SimArmTest, ScoopStallsInDeepHardSoil) {
  // 7 cm: the plunge meets only the burial term, so deeper than ~7.6 cm the micro-camera under the
  // wrist would reach the ground before the stroke starts.
  const Stroke deep = DigStroke(0.0, 0.07);
  EXPECT_NE(deep.fault.find("stalled in the soil"), std::string::npos) << "fault: '" << deep.fault << "'";
  // At the stall some joint carries its full 13.5 N m; the shoulder gauge shows a big load.
  EXPECT_GT(std::abs(deep.microstrain[0]), 100.0);
}

TEST(SimArmTest, RockStopsTheScoopAtContact) {
  // A 10 cm tall rock under the scoop's stroke.
  Rig rig(FlatYard(0.5, {{0.70, 0.0, 0.08, 0.07, 0.04, false}}));
  const RockModel rock = rig.world->rocks()[0];
  ASSERT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.15)).fault.empty());
  const ArmMotionResult r = rig.MoveTrue(rig.ScoopDownAt(0.70, 0.0));
  EXPECT_NE(r.fault.find("rock"), std::string::npos) << r.fault;
  const Eigen::Vector3d tip = rig.arm->ToolInWorld(ArmTool::kGripperScoop).position_m;
  EXPECT_FALSE(rock.Contains(tip));
  // Stopped at the surface: 3 mm further down or sideways is inside the rock.
  bool touching = false;
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(0, 0, -0.003), Eigen::Vector3d(0.003, 0, 0),
                                   Eigen::Vector3d(-0.003, 0, 0)}) {
    touching |= rock.Contains(tip + d);
  }
  EXPECT_TRUE(touching);
  EXPECT_GT(tip.z(), rock.top_z_m() - 0.02);
  EXPECT_GT(rig.arm->TipForceWorldN().z(), 5.0);  // the rock pushes back up
}

TEST(SimArmTest, CollectsASampleIntoTheCacheAndTheRockLeavesTheWorld) {
  // A 4 cm sample on the ground where the scoop comes down.
  auto world = FlatYard(0.5, {{0.70, 0.0, 0.02, 0.015, 0.005, true}});
  const std::uint32_t id = world->rocks()[0].id;
  proto::SimArmOptions o = DefaultSimArmOptions();
  Rig probe(FlatYard(0.5), o);
  // Put the cache's opening just under the scoop's mouth at a carrying pose.
  const JointAngles carry{kPi / 2, DegToRad(-40), DegToRad(100), DegToRad(30), DegToRad(60)};
  const Eigen::Isometry3d T_rover_arm0 = probe.arm->T_rover_arm0();
  const auto t4 = probe.arm->kinematics().FrameTransforms(carry)[4];
  const double a4 = probe.arm->kinematics().constants().a4_m, l5 = probe.arm->kinematics().constants().l5_m;
  const Eigen::Vector3d mouth = T_rover_arm0 * (t4 * Eigen::Vector3d(a4 + 0.5 * l5, 0, 0));
  o.set_cache_x_m(mouth.x());
  o.set_cache_y_m(mouth.y());
  o.set_cache_z_m(mouth.z() - 0.05);
  Rig rig(std::move(world), o);
  // What SimRover hangs its camera-scene rebuild on: called once, after the rock has left the world.
  int removals = 0;
  bool gone_when_called = false;
  rig.arm->SetOnRockRemoved([&] {
    ++removals;
    gone_when_called = rig.world->FindRock(id) == nullptr;
  });

  ASSERT_TRUE(rig.arm->SetGripperOpen(true).ok());
  ASSERT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.08, DegToRad(60))).fault.empty());
  const ArmMotionResult down = rig.MoveTrue(rig.ScoopDownAt(0.70, 0.0, DegToRad(60)));
  ASSERT_TRUE(down.fault.empty()) << down.fault;
  ASSERT_TRUE(rig.arm->SetGripperOpen(false).ok());
  ASSERT_EQ(rig.arm->HeldSampleId(), std::optional<std::uint32_t>(id));
  EXPECT_EQ(rig.world->FindRock(id), nullptr);
  EXPECT_GT(rig.arm->TrueJoints()[4], DegToRad(10));  // the jaw closes on the rock, not past it
  EXPECT_EQ(removals, 1);
  EXPECT_TRUE(gone_when_called);

  ASSERT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.15, rig.arm->TrueJoints()[4])).fault.empty());
  const ArmMotionResult to_cache = rig.MoveTrue({carry[0], carry[1], carry[2], carry[3], rig.arm->TrueJoints()[4]});
  ASSERT_TRUE(to_cache.fault.empty()) << to_cache.fault;
  const Status deposit = rig.arm->SetGripperOpen(true);
  ASSERT_TRUE(deposit.ok()) << deposit.message();
  EXPECT_FALSE(rig.arm->HeldSampleId().has_value());
  ASSERT_EQ(rig.arm->cache().sample_ids().size(), 1u);
  EXPECT_EQ(rig.arm->cache().sample_ids()[0], id);
  EXPECT_GT(rig.arm->cache().used_m3(), 0.0);
  EXPECT_TRUE(rig.arm->DroppedSampleIds().empty());
}

TEST(SimArmTest, FullCacheRefusesASampleAndTheGripperKeepsIt) {
  auto world = FlatYard(0.5, {{0.70, 0.0, 0.02, 0.015, 0.005, true}});
  const std::uint32_t id = world->rocks()[0].id;
  proto::SimArmOptions o = DefaultSimArmOptions();
  Rig probe(FlatYard(0.5), o);
  const JointAngles carry{kPi / 2, DegToRad(-40), DegToRad(100), DegToRad(30), DegToRad(60)};
  const auto t4 = probe.arm->kinematics().FrameTransforms(carry)[4];
  const double a4 = probe.arm->kinematics().constants().a4_m, l5 = probe.arm->kinematics().constants().l5_m;
  const Eigen::Vector3d mouth = probe.arm->T_rover_arm0() * (t4 * Eigen::Vector3d(a4 + 0.5 * l5, 0, 0));
  o.set_cache_x_m(mouth.x());
  o.set_cache_y_m(mouth.y());
  o.set_cache_z_m(mouth.z() - 0.05);
  o.set_cache_volume_m3(10e-6);  // 10 cm^3: smaller than the sample's ~14 cm^3 bulk
  Rig rig(std::move(world), o);
  ASSERT_TRUE(rig.arm->SetGripperOpen(true).ok());
  ASSERT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.08, DegToRad(60))).fault.empty());
  ASSERT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.0, DegToRad(60))).fault.empty());
  ASSERT_TRUE(rig.arm->SetGripperOpen(false).ok());
  ASSERT_EQ(rig.arm->HeldSampleId(), std::optional<std::uint32_t>(id));
  ASSERT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.15, rig.arm->TrueJoints()[4])).fault.empty());
  ASSERT_TRUE(rig.MoveTrue({carry[0], carry[1], carry[2], carry[3], rig.arm->TrueJoints()[4]}).fault.empty());
  const Status refused = rig.arm->SetGripperOpen(true);
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("full"), std::string::npos) << refused.message();
  EXPECT_EQ(rig.arm->HeldSampleId(), std::optional<std::uint32_t>(id));
  EXPECT_TRUE(rig.arm->cache().sample_ids().empty());
}

TEST(SampleCacheTest, RefusesWhatDoesNotFitAndKeepsWhatDid) {
  SampleCache cache(100e-6, 0.5);  // 100 cm^3, rocks fill half of it
  EXPECT_TRUE(cache.Deposit(1, 20e-6).ok());   // takes 40
  EXPECT_TRUE(cache.Deposit(2, 25e-6).ok());   // takes 50: 90 used
  const Status full = cache.Deposit(3, 10e-6);  // would take 20
  EXPECT_FALSE(full.ok());
  EXPECT_NE(full.message().find("full"), std::string::npos);
  EXPECT_NEAR(cache.used_m3(), 90e-6, 1e-12);
  EXPECT_EQ(cache.sample_ids(), (std::vector<std::uint32_t>{1, 2}));
  EXPECT_TRUE(cache.Deposit(4, 5e-6).ok());  // 10 still fits
}

TEST(SimArmTest, MicroCameraImagesTheSurfaceItFaces) {
  Rig rig(FlatYard(0.5));
  // Wrist high, x4 pointing back: the camera (-y4) looks straight down.
  const JointAngles look{kPi / 2, DegToRad(-20), DegToRad(90), DegToRad(110), 0.0};
  const ArmMotionResult r = rig.MoveTrue(look);
  ASSERT_TRUE(r.fault.empty()) << r.fault;
  const ToolPose cam = rig.arm->ToolInWorld(ArmTool::kMicroCamera);
  ASSERT_LT(cam.pointing.z(), -0.99);
  auto image = rig.arm->CaptureMicroImage();
  ASSERT_TRUE(image.ok()) << image.status().message();
  EXPECT_EQ(image->type(), CV_8UC3);
  EXPECT_EQ(image->rows, 128);
  cv::Scalar mean, sd;
  cv::meanStdDev(*image, mean, sd);
  EXPECT_GT(mean[2], 20.0);
  EXPECT_GT(sd[2], 5.0);  // textured, not a flat fill
  // Looking at the sky there is nothing to image.
  ASSERT_TRUE(rig.MoveTrue({kPi / 2, DegToRad(-20), DegToRad(90), DegToRad(-70), 0.0}).fault.empty());
  EXPECT_FALSE(rig.arm->CaptureMicroImage().ok());
}

TEST(SimArmTest, AbraderWorksTheRockItIsPressedOn) {
  // Abrader face (-x4) down: x4 up, theta2 + theta3 + theta4 = -90 deg.
  Rig rig(FlatYard(0.5, {{0.0, 0.0, 0.03, 0.015, 0.0, false}}));
  const JointAngles high{kPi / 2, DegToRad(-30), DegToRad(90), DegToRad(-150), 0.0};
  ASSERT_TRUE(rig.MoveTrue(high).fault.empty());
  // Find where the abrader will come down and put a fresh rig's rock there.
  const JointAngles low{kPi / 2, DegToRad(-15), DegToRad(90), DegToRad(-165), 0.0};
  Rig probe(FlatYard(0.5));
  ASSERT_TRUE(probe.MoveTrue(high).fault.empty());
  const Eigen::Vector3d face_low = [&] {
    const auto t4 = probe.arm->kinematics().Tool(ArmTool::kAbrader, low);
    return Eigen::Vector3d(probe.arm->T_rover_arm0() * t4.position_m);
  }();
  ASSERT_LT(face_low.z(), 0.02);  // the low pose would put the face near or into the ground
  Rig rocky(FlatYard(0.5, {{face_low.x(), face_low.y(), 0.03, 0.02, 0.0, false}}));
  const std::uint32_t id = rocky.world->rocks()[0].id;
  ASSERT_TRUE(rocky.MoveTrue(high).fault.empty());
  const ArmMotionResult press = rocky.MoveTrue(low);
  EXPECT_NE(press.fault.find("abrader stalled against rock"), std::string::npos) << press.fault;
  ASSERT_TRUE(rocky.arm->SetAbraderOn(true).ok());
  EXPECT_TRUE(rocky.arm->abrader_on());
  EXPECT_EQ(rocky.arm->AbradedRockIds(), std::vector<std::uint32_t>{id});
  ASSERT_TRUE(rocky.arm->SetAbraderOn(false).ok());
  EXPECT_FALSE(rocky.arm->abrader_on());
}

// True joints putting a tool, working straight down, at a rover-frame point.
JointAngles ToolDownAt(const Rig& rig, ArmTool tool, const Eigen::Vector3d& p_rover) {
  const MicroArmIk ik(rig.arm->kinematics());
  IkRequest r;
  r.tool = tool;
  r.position_m = rig.arm->T_rover_arm0().inverse() * p_rover;
  const IkResult result = ik.Solve(r);
  EXPECT_TRUE(result.ok()) << ik.Explain(r, result.failure);
  return result.q_rad;
}

TEST(SimArmTest, AbraderSpringPushesBackInProportionToCompression) {
  // A broad, flat rock: its top at 4 cm under the abrader's path.
  Rig rig(FlatYard(0.5, {{0.65, 0.0, 0.08, 0.05, 0.01, false}}));
  const double top = rig.world->rocks()[0].top_z_m() - rig.world->GroundHeight(kRoverX + 0.65, kRoverY);
  ASSERT_TRUE(rig.MoveTrue(ToolDownAt(rig, ArmTool::kAbrader, {0.65, 0.0, top + 0.02})).fault.empty());
  std::vector<double> force;
  std::string fault;
  for (int mm = 0; mm <= 14 && fault.empty(); ++mm) {
    fault = rig.MoveTrue(ToolDownAt(rig, ArmTool::kAbrader, {0.65, 0.0, top - 0.001 * mm})).fault;
    if (fault.empty()) force.push_back(rig.arm->TipForceWorldN().norm());
  }
  ASSERT_GE(force.size(), 10u) << fault;
  EXPECT_LT(force[0], 0.1);                 // touching, not pressed
  EXPECT_NEAR(force[5], 10.0, 0.6);         // 5 mm at 2 N/mm
  EXPECT_NEAR(force[9] - force[4], 10.0, 0.8);
  EXPECT_NE(fault.find("abrader stalled against rock"), std::string::npos) << fault;  // past the travel
  EXPECT_GT(rig.arm->TipForceWorldN().z(), 0.0);
}

TEST(SimArmTest, AShallowPassOnATrenchFloorIsEasierThanADeepBite) {
  // Same final depth, 3 cm: a 2 cm pass then a 1 cm pass along the same line, against one 3 cm bite.
  // Strokes end a step short of the first pass's end, where the face would be fresh soil again.
  Rig two(FlatYard(0.4));
  auto stroke = [](Rig& rig, double depth, int steps = 9) {
    EXPECT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, 0.03)).fault.empty());
    EXPECT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70, -depth)).fault.empty());
    double peak = 0.0;
    for (int k = 1; k <= steps; ++k) {
      EXPECT_TRUE(rig.MoveTrue(rig.ScoopDownAt(0.70 - 0.015 * k, -depth)).fault.empty());
      peak = std::max(peak, std::abs(rig.MeanStrain(5)[0]));
    }
    return peak;
  };
  stroke(two, 0.02, 10);
  const double shallow = stroke(two, 0.03);
  Rig one(FlatYard(0.4));
  const double deep = stroke(one, 0.03);
  EXPECT_LT(shallow, 0.7 * deep) << "shallow " << shallow << " deep " << deep;
  EXPECT_GT(shallow, 0.2 * deep);  // the burial still costs something
}

TEST(SimInstrumentTrayTest, SwingsDownUntilItTouchesTheGround) {
  auto world = FlatYard(0.5);
  SimClock clock;
  const Eigen::Isometry3d pose = RoverPoseOnGround(*world, {kRoverX, kRoverY, 0.0});
  const proto::SimArmOptions o = DefaultSimArmOptions();
  SimInstrumentTray tray(world.get(), &clock, [pose] { return pose; }, o);
  EXPECT_EQ(tray.AngleRad(), 0.0);
  auto part = tray.MoveTo(DegToRad(20));
  ASSERT_TRUE(part.ok());
  EXPECT_FALSE(*part);
  EXPECT_NEAR(tray.AngleRad(), DegToRad(20), 1e-9);
  auto down = tray.MoveTo(DegToRad(90));
  ASSERT_TRUE(down.ok());
  EXPECT_TRUE(*down);
  // Pad height 0.12 - 0.18 sin(a) reaches the ground at asin(2/3) = 41.8 deg.
  EXPECT_NEAR(RadToDeg(tray.AngleRad()), RadToDeg(std::asin(0.12 / 0.18)), 0.1);
  EXPECT_EQ(tray.ContactId(), std::optional<std::uint32_t>(0));
  auto up = tray.MoveTo(0.0);
  ASSERT_TRUE(up.ok());
  EXPECT_FALSE(*up);
  EXPECT_FALSE(tray.MoveTo(DegToRad(120)).ok());  // beyond the linkage's travel
}

TEST(SimInstrumentTrayTest, TouchesASampleBeforeTheGround) {
  const proto::SimArmOptions o = DefaultSimArmOptions();
  // The pad's ground contact point, with a 5 cm tall sample under it.
  const double a = std::asin(0.12 / 0.18);
  const double x = o.tray_pivot_x_m() - o.tray_link_m() * std::cos(a);
  auto world = FlatYard(0.5, {{x, 0.0, 0.03, 0.03, 0.01, true}});
  const std::uint32_t id = world->rocks()[0].id;
  SimClock clock;
  const Eigen::Isometry3d pose = RoverPoseOnGround(*world, {kRoverX, kRoverY, 0.0});
  SimInstrumentTray tray(world.get(), &clock, [pose] { return pose; }, o);
  auto down = tray.MoveTo(DegToRad(90));
  ASSERT_TRUE(down.ok());
  EXPECT_TRUE(*down);
  EXPECT_LT(tray.AngleRad(), a - DegToRad(3));
  EXPECT_EQ(tray.ContactId(), std::optional<std::uint32_t>(id));
}

TEST(SimArmTest, RidesOnTheDrivesTruePose) {
  auto world = FlatYard(0.5);
  SimClock clock;
  SimDrive drive(world.get(), &clock, DefaultSimDriveOptions());
  SimArm arm(world.get(), &clock, FollowTruePose(world.get(), &drive), DefaultSimArmOptions());
  const Eigen::Vector3d before = arm.ToolInWorld(ArmTool::kGripperScoop).position_m;
  // Mount and home pose put the stowed scoop ahead of the body, on the centre line.
  const Pose2 start = *drive.TruePose();
  EXPECT_NEAR(before.x() - start.x_m, 0.30 + 0.0752 + 0.2847 * std::cos(DegToRad(80)), 1e-3);
  EXPECT_NEAR(before.y() - start.y_m, 0.0, 1e-9);
  drive.Forward(25.0);  // a metre commanded
  const Pose2 end = *drive.TruePose();
  const Eigen::Vector3d after = arm.ToolInWorld(ArmTool::kGripperScoop).position_m;
  const Eigen::Vector3d expected = RoverPoseOnGround(*world, end) * (RoverPoseOnGround(*world, start).inverse() * before);
  EXPECT_LT((after - expected).norm(), 1e-9);
  EXPECT_GT(after.x() - before.x(), 0.5);
}

TEST(SimArmOptionsTest, RejectsNonsenseWithAReason) {
  proto::SimArmOptions o = DefaultSimArmOptions();
  EXPECT_TRUE(ValidateSimArmOptions(o).ok()) << ValidateSimArmOptions(o).message();
  o.mutable_joints(2)->set_home_deg(179.0);  // window past the 175 deg limit
  Status s = ValidateSimArmOptions(o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joints[2]"), std::string::npos) << s.message();
  o = DefaultSimArmOptions();
  o.mutable_joints()->RemoveLast();
  EXPECT_FALSE(ValidateSimArmOptions(o).ok());
  o = DefaultSimArmOptions();
  o.set_gripper_open_deg(-5.0);
  EXPECT_FALSE(ValidateSimArmOptions(o).ok());
}

}  // namespace
}  // namespace rover

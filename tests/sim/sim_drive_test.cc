#include "rover_server/sim/sim_drive.h"

#include <chrono>
#include <cmath>
#include <future>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "rover_server/sim/roaming_eval.h"

namespace rover {
namespace {

constexpr double kForwardS = 5.0;  // one 20 cm bang-bang increment at 0.04 m/s
constexpr double kTurnS = 5.0;     // one 10 deg increment at 2 deg/s

struct RockSpec {
  double x, y, radius, half_height, embed;
};

// A flat 10 x 10 m yard of one softness, with only the rocks given.
SimWorld FlatWorld(double softness, const std::vector<RockSpec>& rocks = {}) {
  proto::World w;
  w.set_name("flat");
  w.set_size_x_m(10.0);
  w.set_size_y_m(10.0);
  w.set_base_softness(softness);
  w.set_start_x_m(1.0);
  w.set_start_y_m(5.0);
  for (const RockSpec& r : rocks) {
    auto* rock = w.add_rocks();
    rock->set_x_m(r.x);
    rock->set_y_m(r.y);
    rock->set_radius_x_m(r.radius);
    rock->set_radius_y_m(r.radius);
    rock->set_radius_z_m(r.half_height);
    rock->set_embed_m(r.embed);
  }
  auto world = SimWorld::FromProto(w);
  EXPECT_TRUE(world.ok()) << world.status().message();
  return std::move(world).value();
}

double RockHeight(const SimWorld& world, const RockModel& rock) {
  return rock.top_z_m() - world.GroundHeight(rock.center_m.x(), rock.center_m.y());
}

// Samples the rover's plan footprint (body and six wheels, from the options' geometry) every
// 5 mm and returns how many samples lie on a rock taller than `min_height_m` or outside the yard.
// Written independently of the drive's own ellipse test.
int FootprintViolations(const SimWorld& world, const proto::SimDriveOptions& o, const Pose2& pose,
                        double min_height_m) {
  const auto& g = o.geometry();
  struct Box {
    double cx, cy, hx, hy;
  };
  std::vector<Box> boxes = {{0, 0, g.body_length_m() / 2, g.body_width_m() / 2}};
  for (double x : {g.wheelbase_m() / 2, 0.0, -g.wheelbase_m() / 2}) {
    for (double y : {g.track_m() / 2, -g.track_m() / 2}) {
      boxes.push_back({x, y, g.wheel_radius_m(), g.wheel_width_m() / 2});
    }
  }
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  int violations = 0;
  for (const Box& b : boxes) {
    for (double u = -b.hx; u <= b.hx + 1e-9; u += 0.005) {
      for (double v = -b.hy; v <= b.hy + 1e-9; v += 0.005) {
        const double bx = b.cx + u, by = b.cy + v;
        const double x = pose.x_m + c * bx - s * by, y = pose.y_m + s * bx + c * by;
        if (!world.InsideYard(x, y)) {
          ++violations;
          continue;
        }
        for (const RockModel& rock : world.rocks()) {
          if (RockHeight(world, rock) <= min_height_m) continue;
          if (rock.TopAt(x, y) > world.GroundHeight(x, y) + 0.001) ++violations;
        }
      }
    }
  }
  return violations;
}

TEST(SimDriveTest, SameSeedSameRunDifferentSeedDifferentRun) {
  auto world = SimWorld::LoadFile(DefaultDeployDir() + "/worlds/roaming_yard.textproto");
  ASSERT_TRUE(world.ok()) << world.status().message();
  auto run = [&](std::uint64_t seed) {
    proto::SimDriveOptions o = DefaultSimDriveOptions();
    o.set_seed(seed);
    SimClock clock;
    SimDrive drive(&*world, &clock, o);
    std::vector<Pose2> poses;
    for (int i = 0; i < 30; ++i) {
      if (i % 4 == 3) {
        drive.TurnInPlace(kTurnS, i % 8 == 3 ? TurnDirection::kLeft : TurnDirection::kRight);
      } else {
        drive.Forward(kForwardS);
      }
      poses.push_back(*drive.TruePose());
    }
    return poses;
  };
  const auto a = run(42), b = run(42), c = run(43);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x_m, b[i].x_m) << "move " << i;
    EXPECT_EQ(a[i].y_m, b[i].y_m) << "move " << i;
    EXPECT_EQ(a[i].yaw_rad, b[i].yaw_rad) << "move " << i;
  }
  EXPECT_GT(std::hypot(a.back().x_m - c.back().x_m, a.back().y_m - c.back().y_m), 1e-3);
}

TEST(SimDriveTest, ReportsOdometryNotTheTruth) {
  const SimWorld world = FlatWorld(0.9);
  SimClock clock;
  SimDrive drive(&world, &clock, DefaultSimDriveOptions());
  const Pose2 before = *drive.TruePose();
  const DriveResult r = drive.Forward(kForwardS);
  EXPECT_DOUBLE_EQ(r.duration_s, kForwardS);
  EXPECT_DOUBLE_EQ(r.distance_m, 0.04 * kForwardS);
  EXPECT_FALSE(r.collided);
  EXPECT_FALSE(r.stopped);
  const Pose2 after = *drive.TruePose();
  EXPECT_LT(std::hypot(after.x_m - before.x_m, after.y_m - before.y_m), 0.9 * r.distance_m);
  EXPECT_NEAR(clock.NowS(), kForwardS, 1e-9);
}

TEST(SimDriveTest, StopsAtATallRockAndNeverEntersIt) {
  // 0.28 m tall: above the climb limit and the body's clearance.
  const SimWorld world = FlatWorld(0.3, {{2.2, 5.0, 0.15, 0.15, 0.02}});
  const proto::SimDriveOptions o = DefaultSimDriveOptions();
  SimClock clock;
  SimDrive drive(&world, &clock, o);
  int collisions = 0;
  for (int i = 0; i < 20; ++i) {
    const DriveResult r = drive.Forward(kForwardS);
    if (r.collided) {
      ++collisions;
      EXPECT_LT(r.duration_s, kForwardS);
      EXPECT_NEAR(r.distance_m, 0.04 * r.duration_s, 1e-12);  // odometry of the time run
    }
    ASSERT_EQ(FootprintViolations(world, o, *drive.TruePose(), 0.0), 0) << "move " << i;
  }
  EXPECT_GE(collisions, 1);
  // The checker does see an overlap when there is one.
  EXPECT_GT(FootprintViolations(world, o, {2.2 - 0.3, 5.0, 0.0}, 0.0), 0);
  // It stopped at the rock, not short of it: the front wheels' leading edge is within 2 cm of
  // the rock's outline (heading drift moves the contact point off the centre line a little).
  const Pose2 p = *drive.TruePose();
  const double front_x = p.x_m + (0.25 + 0.065) * std::cos(p.yaw_rad);
  EXPECT_GT(front_x, 2.2 - 0.15 - 0.02);
  // Pushing on gets nowhere.
  const DriveResult again = drive.Forward(kForwardS);
  EXPECT_TRUE(again.collided);
  EXPECT_LT(again.duration_s, 0.2);
}

TEST(SimDriveTest, TurningIntoARockIsBlocked) {
  // A tall rock 1 cm off the front-left wheel's outer edge: turning left swings that wheel into it.
  const SimWorld world = FlatWorld(0.3, {{1.0 + 0.25, 5.0 + 0.20 + 0.03 + 0.10, 0.09, 0.1, 0.0}});
  const proto::SimDriveOptions o = DefaultSimDriveOptions();
  SimClock clock;
  SimDrive drive(&world, &clock, o);
  ASSERT_EQ(FootprintViolations(world, o, *drive.TruePose(), 0.0), 0);
  bool collided = false;
  for (int i = 0; i < 9 && !collided; ++i) {
    collided = drive.TurnInPlace(kTurnS, TurnDirection::kLeft).collided;
    ASSERT_EQ(FootprintViolations(world, o, *drive.TruePose(), 0.0), 0) << "turn " << i;
  }
  EXPECT_TRUE(collided);
}

TEST(SimDriveTest, YardEdgeIsAWall) {
  const SimWorld world = FlatWorld(0.3);
  const proto::SimDriveOptions o = DefaultSimDriveOptions();
  SimClock clock;
  SimDrive drive(&world, &clock, o, {1.0, 5.0, kPi});  // facing the x = 0 edge
  bool collided = false;
  for (int i = 0; i < 10 && !collided; ++i) {
    collided = drive.Forward(kForwardS).collided;
    ASSERT_EQ(FootprintViolations(world, o, *drive.TruePose(), 1e9), 0) << "move " << i;
  }
  EXPECT_TRUE(collided);
  EXPECT_LT(drive.TruePose()->x_m, 0.35);  // got to the wall before stopping
}

TEST(SimDriveTest, ClimbsALowRockUnderOneSide) {
  // 0.05 m tall, under the left wheels' track: climbable.
  const SimWorld world = FlatWorld(0.3, {{1.8, 5.2, 0.05, 0.03, 0.01}});
  ASSERT_LE(RockHeight(world, world.rocks()[0]), 0.065);
  SimClock clock;
  SimDrive drive(&world, &clock, DefaultSimDriveOptions());
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(drive.Forward(kForwardS).collided) << "move " << i;
  EXPECT_GT(drive.TruePose()->x_m, 1.8 + 0.4);  // all three left wheels went over it
  EXPECT_GE(drive.stats().rock_climbs, 3);
}

TEST(SimDriveTest, StraddlesARockBetweenItsWheels) {
  // 0.10 m: too tall for a wheel, low enough for the body's 0.12 m clearance, and narrow.
  const SimWorld world = FlatWorld(0.3, {{1.8, 5.0, 0.05, 0.06, 0.02}});
  ASSERT_GT(RockHeight(world, world.rocks()[0]), 0.065);
  ASSERT_LT(RockHeight(world, world.rocks()[0]), 0.12);
  proto::SimDriveOptions o = DefaultSimDriveOptions();
  o.mutable_slip()->set_heading_drift_stddev_deg_per_m(0.0);  // keep it between the tracks
  o.mutable_slip()->set_side_slip_stddev(0.0);
  SimClock clock;
  SimDrive drive(&world, &clock, o);
  for (int i = 0; i < 8; ++i) EXPECT_FALSE(drive.Forward(kForwardS).collided) << "move " << i;
  EXPECT_GT(drive.TruePose()->x_m, 1.8 + 0.3);
}

// Mean and standard deviation of the true motion of one increment, over many seeds, from the
// same start on flat ground of one softness.
struct IncrementStats {
  double mean_forward_m = 0, mean_dyaw_deg = 0, sd_dyaw_deg = 0;
};
IncrementStats MeasureIncrements(double softness, bool turn, int n = 300) {
  const SimWorld world = FlatWorld(softness);
  IncrementStats s;
  std::vector<double> dyaw;
  for (int seed = 1; seed <= n; ++seed) {
    proto::SimDriveOptions o = DefaultSimDriveOptions();
    o.set_seed(seed);
    SimClock clock;
    SimDrive drive(&world, &clock, o);
    const DriveResult r =
        turn ? drive.TurnInPlace(kTurnS, TurnDirection::kLeft) : drive.Forward(kForwardS);
    EXPECT_FALSE(r.collided);
    const Pose2 p = *drive.TruePose();
    s.mean_forward_m += (p.x_m - 1.0) / n;
    dyaw.push_back(RadToDeg(p.yaw_rad));
  }
  for (double d : dyaw) s.mean_dyaw_deg += d / n;
  for (double d : dyaw) s.sd_dyaw_deg += (d - s.mean_dyaw_deg) * (d - s.mean_dyaw_deg) / (n - 1);
  s.sd_dyaw_deg = std::sqrt(s.sd_dyaw_deg);
  return s;
}

// Bands from the defaults: forward slip 0.04 + 0.40 s, so a 20 cm increment makes ~0.184 m at
// softness 0.1 and ~0.120 m at 0.9 (+-0.05 per-move spread, 300 draws).
TEST(SimDriveTest, SoftSoilSlipsMoreThanHardSoil) {
  const IncrementStats hard = MeasureIncrements(0.1, false);
  const IncrementStats soft = MeasureIncrements(0.9, false);
  EXPECT_LT(soft.mean_forward_m, hard.mean_forward_m - 0.04);
  EXPECT_GT(hard.mean_forward_m, 0.175);
  EXPECT_LT(hard.mean_forward_m, 0.195);
  EXPECT_GT(soft.mean_forward_m, 0.105);
  EXPECT_LT(soft.mean_forward_m, 0.135);
}

// Heading drift: 5 deg/m per move and +-0.02 side slip give ~1.2 deg (1 sigma) per increment on
// hard ground, unbiased.
TEST(SimDriveTest, HeadingDriftsWhileDrivingStraightWithinBand) {
  const IncrementStats hard = MeasureIncrements(0.1, false);
  EXPECT_LT(std::abs(hard.mean_dyaw_deg), 0.3);
  EXPECT_GT(hard.sd_dyaw_deg, 0.6);
  EXPECT_LT(hard.sd_dyaw_deg, 2.0);
}

// Turn slip 0.05 + 0.30 s: a 10 deg turn makes ~9.2 deg at softness 0.1 and ~6.8 deg at 0.9;
// the thesis measured 8.26 deg for a commanded 10 (3.3.1) on its yard.
TEST(SimDriveTest, TurnsUnderRotateMoreInSoftSoil) {
  const IncrementStats hard = MeasureIncrements(0.1, true);
  const IncrementStats soft = MeasureIncrements(0.9, true);
  EXPECT_LT(soft.mean_dyaw_deg, hard.mean_dyaw_deg - 1.5);
  EXPECT_GT(hard.mean_dyaw_deg, 8.8);
  EXPECT_LT(hard.mean_dyaw_deg, 9.6);
  EXPECT_GT(soft.mean_dyaw_deg, 6.3);
  EXPECT_LT(soft.mean_dyaw_deg, 7.3);
}

TEST(SimDriveTest, StopFromAnotherThreadInterruptsAMotion) {
  const SimWorld world = FlatWorld(0.3);
  SimClock clock(100.0);  // paced: 100 simulated seconds per wall second
  SimDrive drive(&world, &clock, DefaultSimDriveOptions());
  constexpr double kLongS = 3000.0;  // 30 wall seconds if Stop() were ignored
  auto motion = std::async(std::launch::async, [&] { return drive.TurnInPlace(kLongS, TurnDirection::kLeft); });
  // Wait (bounded) until the motion is under way, then stop it.
  for (int i = 0; i < 2000 && clock.NowS() < 1.0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_GE(clock.NowS(), 1.0);
  drive.Stop();
  const DriveResult r = motion.get();
  EXPECT_TRUE(r.stopped);
  EXPECT_FALSE(r.collided);
  EXPECT_LT(r.duration_s, kLongS);
  EXPECT_NEAR(r.rotation_rad, DegToRad(2.0) * r.duration_s, 1e-9);
  // A motion that starts after Stop() returned runs normally.
  const DriveResult next = drive.Forward(0.5);
  EXPECT_FALSE(next.stopped);
  EXPECT_DOUBLE_EQ(next.duration_s, 0.5);
}

TEST(SimDriveTest, RejectsNonsenseOptionsWithAReason) {
  proto::SimDriveOptions o = DefaultSimDriveOptions();
  EXPECT_TRUE(ValidateSimDriveOptions(o).ok());
  o.set_step_s(0.5);
  Status s = ValidateSimDriveOptions(o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("step_s"), std::string::npos);
  o = DefaultSimDriveOptions();
  o.mutable_geometry()->set_max_climb_height_m(0.2);
  EXPECT_FALSE(ValidateSimDriveOptions(o).ok());
}

// Table 4.1 (reactive run): dead reckoning off by 1.34 m on average, 2.83 m at most. The band is
// generous; sim_drive_eval prints the exact statistics.
TEST(RoamingEvalTest, DeadReckoningErrorIsNearTheThesisOnRoamingRuns) {
  auto world = SimWorld::LoadFile(DefaultDeployDir() + "/worlds/roaming_yard.textproto");
  ASSERT_TRUE(world.ok()) << world.status().message();
  std::vector<RoamingRunResult> runs;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    runs.push_back(RunRoaming(*world, DefaultSimDriveOptions(), seed));
  }
  const RoamingSummary s = Summarize(runs);
  EXPECT_DOUBLE_EQ(s.mean_forwards, 48.0);
  EXPECT_GT(s.mean_turns, 20.0);
  EXPECT_LT(s.mean_turns, 60.0);
  EXPECT_GT(s.mean_of_mean_error_m, 0.7);
  EXPECT_LT(s.mean_of_mean_error_m, 1.8);
  EXPECT_GT(s.mean_of_max_error_m, 1.4);
  EXPECT_LT(s.mean_of_max_error_m, 3.5);
  // A perfect drive would leave dead reckoning exact: the error comes from the model.
  proto::SimDriveOptions ideal = DefaultSimDriveOptions();
  auto* sl = ideal.mutable_slip();
  sl->set_forward_slip_at_softness_0(0);
  sl->set_forward_slip_at_softness_1(0);
  sl->set_forward_slip_stddev(0);
  sl->set_side_slip_stddev(0);
  sl->set_heading_drift_stddev_deg_per_m(0);
  sl->set_turn_slip_at_softness_0(0);
  sl->set_turn_slip_at_softness_1(0);
  sl->set_turn_slip_stddev(0);
  sl->set_turn_creep_stddev_m_per_s(0);
  auto* r = ideal.mutable_rocks();
  r->set_climb_slowdown(0);
  r->set_climb_yaw_kick_stddev_deg(0);
  r->set_snag_probability(0);
  const RoamingRunResult exact = RunRoaming(*world, ideal, 1);
  EXPECT_LT(exact.max_error_m, 0.02);
}

}  // namespace
}  // namespace rover

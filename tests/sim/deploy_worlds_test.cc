// The yards shipped in deploy/worlds: every one loads, and the thesis's four trials are there.
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

TEST(DeployWorldsTest, EveryShippedWorldLoadsWithAClearStart) {
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(DefaultDeployDir() + "/worlds")) {
    if (entry.path().extension() != ".textproto") continue;
    auto world = SimWorld::LoadFile(entry.path().string());
    ASSERT_TRUE(world.ok()) << world.status().message();
    names.insert(world->spec().name());
    const Pose2 start = world->start_pose();
    EXPECT_TRUE(world->InsideYard(start.x_m, start.y_m)) << entry.path();
    EXPECT_TRUE(world->RocksNear(start.x_m, start.y_m, 0.35).empty()) << entry.path() << ": a rock at the start";
    for (const auto& goal : world->spec().goals()) {
      EXPECT_TRUE(world->InsideYard(goal.x_m(), goal.y_m())) << entry.path();
    }
  }
  for (const char* trial : {"roaming_yard", "unobstructed_goal", "obstructed_goal", "sample_field"}) {
    EXPECT_TRUE(names.count(trial)) << "missing the thesis trial world " << trial;
  }
}

TEST(DeployWorldsTest, TheSampleFieldIsDenseInCollectableRocks) {
  auto world = SimWorld::LoadFile(DefaultDeployDir() + "/worlds/sample_field.textproto");
  ASSERT_TRUE(world.ok());
  int samples = 0;
  for (const auto& rock : world->rocks()) {
    if (!rock.sample) continue;
    ++samples;
    EXPECT_GE(2 * rock.radii_m.x(), 0.02 - 1e-9);
    EXPECT_LE(2 * rock.radii_m.x(), 0.06 + 1e-9);
  }
  EXPECT_GT(samples, 40);  // 2.5 per square metre over 36 m^2, less what did not fit
}

}  // namespace
}  // namespace rover

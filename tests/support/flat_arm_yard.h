#pragma once

// A flat yard of one softness with rocks placed in the frame of a rover standing at its start:
// the bench the arm's simulator tests and the routines' tests share.

#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "proto/world.pb.h"
#include "rover_server/sim/world.h"

namespace rover::testing {

inline constexpr double kRoverX = 2.0, kRoverY = 5.0;  // facing +x

struct YardRock {
  double x_rover, y_rover, radius, half_height, embed;
  bool sample;
};

inline std::unique_ptr<SimWorld> FlatYard(double softness, const std::vector<YardRock>& rocks = {}) {
  proto::World w;
  w.set_name("flat");
  w.set_size_x_m(10.0);
  w.set_size_y_m(10.0);
  w.set_base_softness(softness);
  w.set_start_x_m(kRoverX);
  w.set_start_y_m(kRoverY);
  for (const YardRock& r : rocks) {
    auto* rock = w.add_rocks();
    rock->set_x_m(kRoverX + r.x_rover);
    rock->set_y_m(kRoverY + r.y_rover);
    rock->set_radius_x_m(r.radius);
    rock->set_radius_y_m(r.radius);
    rock->set_radius_z_m(r.half_height);
    rock->set_embed_m(r.embed);
    rock->set_sample(r.sample);
  }
  auto world = SimWorld::FromProto(w);
  EXPECT_TRUE(world.ok()) << world.status().message();
  return std::make_unique<SimWorld>(std::move(world).value());
}

}  // namespace rover::testing

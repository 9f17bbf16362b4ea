#pragma once

// Worlds for the simulated-camera tests: the deployed roaming yard, and small hand-built yards
// whose content each test controls.
#include <string>

#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "proto/world.pb.h"
#include "rover_server/sim/world.h"

namespace rover::testing {

inline SimWorld RoamingYard() {
  StatusOr<SimWorld> world = SimWorld::LoadFile(DefaultDeployDir() + "/worlds/roaming_yard.textproto");
  EXPECT_TRUE(world.ok()) << world.status().message();
  return std::move(world).value();
}

// A level 6 x 6 m yard with no random fill: only the rocks a test adds.
inline proto::World FlatYardSpec() {
  proto::World w;
  w.set_name("flat_test_yard");
  w.set_size_x_m(6.0);
  w.set_size_y_m(6.0);
  w.mutable_sun()->set_azimuth_deg(140.0);
  w.mutable_sun()->set_elevation_deg(40.0);
  w.set_start_x_m(1.0);
  w.set_start_y_m(3.0);
  return w;
}

inline proto::Rock* AddRock(proto::World* w, double x, double y, double radius_m, double height_m) {
  proto::Rock* rock = w->add_rocks();
  rock->set_x_m(x);
  rock->set_y_m(y);
  rock->set_radius_x_m(radius_m);
  rock->set_radius_y_m(radius_m);
  rock->set_radius_z_m(height_m);
  rock->set_embed_m(0.3 * height_m);
  return rock;
}

inline SimWorld Build(const proto::World& spec) {
  StatusOr<SimWorld> world = SimWorld::FromProto(spec);
  EXPECT_TRUE(world.ok()) << world.status().message();
  return std::move(world).value();
}

}  // namespace rover::testing

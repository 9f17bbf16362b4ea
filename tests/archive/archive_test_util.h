#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "common/framing/frame_codec.h"
#include "proto/envelope.pb.h"
#include "rover_server/archive/archive_writer.h"

namespace rover::testing {

// A fresh path in the test's temp folder, named for the running test, with no file at it yet.
inline std::string FreshArchivePath(const std::string& tag = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string path = ::testing::TempDir() + "/" + info->test_suite_name() + "_" + info->name() + tag +
                           ".rover-archive";
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  return path;
}

inline proto::Envelope Ack(std::uint32_t client, std::uint32_t seq, proto::AckState state, std::uint32_t pct = 0,
                           const std::string& name = "drive_forward") {
  proto::Envelope e = NewEnvelope();
  auto* a = e.mutable_ack();
  a->set_client_id(client);
  a->set_sequence(seq);
  a->set_state(state);
  a->set_progress_pct(pct);
  a->set_command_name(name);
  a->set_message(proto::AckState_Name(state));
  return e;
}

inline proto::Envelope Telemetry(double t_s, double x_m) {
  proto::Envelope e = NewEnvelope();
  e.mutable_telemetry()->set_rover_time_s(t_s);
  e.mutable_telemetry()->mutable_estimate()->set_x_m(x_m);
  return e;
}

// A stereo pair or terrain map of about `bytes` bytes (incompressible content is not needed:
// SQLite stores blobs as they are).
inline proto::Envelope Blob(int body_case, std::size_t bytes, double t_s) {
  proto::Envelope e = NewEnvelope();
  if (body_case == proto::Envelope::kStereoPair) {
    e.mutable_stereo_pair()->set_rover_time_s(t_s);
    e.mutable_stereo_pair()->mutable_left()->set_data(std::string(bytes / 2, 'l'));
    e.mutable_stereo_pair()->mutable_right()->set_data(std::string(bytes / 2, 'r'));
  } else {
    e.mutable_terrain_map()->set_rover_time_s(t_s);
    e.mutable_terrain_map()->mutable_points_xyz_m()->Resize(static_cast<int>(bytes / 4), 1.0f);
  }
  return e;
}

}  // namespace rover::testing

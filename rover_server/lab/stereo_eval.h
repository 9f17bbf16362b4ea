#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/camera/stereo_rig.h"
#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/perception.pb.h"
#include "rover_server/lab/opencv_peer_map.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {

// Terrain maps of rendered pairs graded against the renderer's truth (the simulated figures of
// docs/terrain_maps.md): 3-D error by range, the worst error inside the look-ahead, how much of the rocks a
// map covers, and how many points land on plain soil.
struct StereoEvalOptions {
  int poses = 20;
  // When not empty: grade these rover poses (world frame), in order, instead of `poses` drawn at
  // random (a view the console showed, say).
  std::vector<Pose2> given_poses;
  // When >= 0 (and no poses are given): of the `poses` drawn at random, grade only this one, with
  // the same pose and sensor noise as in the whole draw, so a map that the per-map rows single out
  // is graded again exactly. (A given pose renders with another noise, and its row prints the pose
  // rounded.)
  int only_map = -1;
  // Of the poses drawn, grade only those i with i % shard_count == shard_index (--shard K/N:
  // index K - 1); each pose keeps its draw and noise, so the shards add up to the whole sweep.
  int shard_index = 0, shard_count = 1;
  // Draw poses coming up to a rock (a rock's edge within 0.45 m ahead, in the ground patches
  // between the wheels) instead of poses 0.4-1.6 m from one.
  bool approach = false;
  std::uint64_t seed = 1;
  bool full_resolution = false;
  double lookahead_m = 1.5;      // thesis 3.2: obstacles matter within 1.5 m
  double bad_error_m = 0.10;     // an error this large inside the look-ahead counts as a failure
  std::string dump_dir;          // when set: an error picture of every map (eval_NN.png)
  // When set: grade this OpenCV matcher's dense maps (opencv_peer_map.h) instead of the terrain
  // mapper's, on the same renders.
  std::optional<PeerStereo> peer;
};

// One map's share of the figures, so that the map behind a low coverage or a bad point can be
// found and graded alone (`--map`, or its pose with `--pose`).
struct StereoEvalMap {
  int index = 0;                         // its number among the poses (the sensor noise's seed)
  Pose2 pose;                            // the rover's pose in the world
  std::size_t map_points = 0;            // every point the map returned
  std::size_t points = 0;                // ... of them, those graded (a 3-D point and a truth)
  std::size_t points_in_lookahead = 0;
  std::size_t bad_in_lookahead = 0;
  std::size_t rock_pixels = 0;           // rock pixels inside the look-ahead
  std::size_t rock_mesh_covered = 0;     // ... near a point or inside the mesh
  std::size_t unseen = 0;                // ... uncovered and not seen whole by both cameras
  std::size_t outside_area = 0;
  std::size_t unmatched = 0;
  std::size_t not_interesting = 0;
  double time_ms = 0.0;
};

struct StereoEvalResult {
  int maps = 0;
  std::vector<StereoEvalMap> per_map;   // in the order the poses were graded
  std::size_t points = 0;
  double median_error_at_half_m = 0.0;  // points at true range 0.4-0.6 m
  double median_error_m = 0.0;
  double max_error_in_lookahead_m = 0.0;
  std::size_t bad_in_lookahead = 0;     // points inside the look-ahead with error > bad_error_m
  std::size_t maps_with_bad = 0;        // maps with at least one of them
  std::size_t points_in_lookahead = 0;
  // Of bad_in_lookahead, those whose estimate is on a true surface within a pixel of where the
  // point is (a rock's outline measured, the point placed beside it), the rest being mismatches.
  std::size_t bad_at_outline_in_lookahead = 0;
  // Pixels inside the mesh's triangles whose true range is inside the look-ahead, and those
  // where the mesh's interpolated surface is more than bad_error_m from the truth.
  std::size_t mesh_pixels_in_lookahead = 0;
  std::size_t mesh_pixels_off_in_lookahead = 0;
  double rock_coverage = 0.0;           // rock pixels inside the look-ahead near a map point
  double rock_mesh_coverage = 0.0;      // ... near a point or inside the map's mesh (long edges cut)
  // Where the rock pixels inside the look-ahead that no point or mesh covers are, as fractions of
  // all those rock pixels (they sum to 1 - rock_mesh_coverage): not seen whole by both cameras
  // (outside the right image, occluded from it, or within half a window of an edge: no stereo
  // can match them), outside the map's search area, near an interesting candidate that did not
  // match, or never found interesting.
  double uncovered_unseen = 0.0;
  double uncovered_outside_area = 0.0;
  double uncovered_unmatched = 0.0;
  double uncovered_not_interesting = 0.0;
  // rock_mesh_coverage counted over the rock pixels both cameras see (the first class left out).
  double rock_mesh_coverage_seen = 0.0;
  // ... of those pixels, the ones half the final step or more inside their rock's outline: what a
  // map whose points lie a step apart can be asked to cover (the strip outside them is the
  // outline's own pixel and the one inside it at Level 4).
  double rock_mesh_coverage_seen_interior = 0.0;
  double seen_interior_fraction = 0.0;  // the share of those pixels in the interior
  double soil_fraction = 0.0;           // points on plain soil: more than 6 px from any rock
  double median_time_ms = 0.0;
  double median_points_per_map = 0.0;
};

// Renders `options.poses` random poses of the yard (clear of rocks), maps each with `map_options`
// through `calibration` (what the rover believes) and grades it against the renderer's truth.
StatusOr<StereoEvalResult> EvaluateStereoOnSim(const SimWorld& world, const StereoRenderer& renderer,
                                               const StereoRig& calibration, const proto::PerceptionOptions& options,
                                               const StereoEvalOptions& eval);

}  // namespace rover

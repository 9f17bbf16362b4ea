#include "rover_server/estimation/pose_estimator.h"

#include <cmath>
#include <cstdio>
#include <unordered_set>

#include "rover_server/estimation/correspondence_registration.h"

namespace rover {

void VoxelThin(double voxel_m, std::vector<Eigen::Vector3f>* points, std::vector<float>* sigma_m) {
  if (!(voxel_m > 0.0)) return;
  const bool with_sigma = sigma_m && sigma_m->size() == points->size();
  std::unordered_set<std::int64_t> seen;
  seen.reserve(points->size());
  std::size_t kept = 0;
  for (std::size_t i = 0; i < points->size(); ++i) {
    const Eigen::Vector3f& p = (*points)[i];
    if (!p.allFinite()) continue;
    const auto cell = [&](float v) { return static_cast<std::int64_t>(std::floor(v / voxel_m)) & 0x1fffff; };
    const std::int64_t key = cell(p.x()) | (cell(p.y()) << 21) | (cell(p.z()) << 42);
    if (!seen.insert(key).second) continue;
    (*points)[kept] = p;
    if (with_sigma) (*sigma_m)[kept] = (*sigma_m)[i];
    ++kept;
  }
  points->resize(kept);
  if (with_sigma) sigma_m->resize(kept);
}

PoseEstimator::PoseEstimator(const proto::EstimationOptions& options, const Pose2& start)
    : options_(options), ekf_(options.ekf(), start), dead_reckoned_(start) {}

void PoseEstimator::ApplyOdometry(double distance_m, double rotation_rad) {
  if (std::isfinite(distance_m) && distance_m != 0.0) {
    ekf_.PredictForward(distance_m);
    dead_reckoned_ = dead_reckoned_.Compose({distance_m, 0.0, 0.0});
  }
  if (std::isfinite(rotation_rad) && rotation_rad != 0.0) {
    ekf_.PredictTurn(rotation_rad);
    dead_reckoned_ = dead_reckoned_.Compose({0.0, 0.0, rotation_rad});
  }
}

PoseEstimator::VisionStep PoseEstimator::ApplyTerrainMap(const std::vector<Eigen::Vector3f>& points_rover_m,
                                                         const std::vector<float>& range_sigma_m,
                                                         const std::vector<Eigen::Vector3f>& tracked_previous_m,
                                                         const std::vector<Eigen::Vector3f>& tracked_current_m) {
  VisionStep step;
  std::vector<Eigen::Vector3f> points = points_rover_m;
  std::vector<float> sigma = range_sigma_m;
  if (sigma.size() != points.size()) sigma.assign(points.size(), 0.f);
  VoxelThin(options_.voxel_m(), &points, &sigma);

  if (!options_.enabled() || !has_previous_) {
    ekf_.Rebase();
    step.summary = options_.enabled() ? "first map: nothing to register against" : "estimation off: dead reckoning";
  } else {
    step.registered = true;
    // The initial guess: the motion the filter predicts since the previous map (dead reckoning).
    const Eigen::Vector3d predicted = ekf_.PredictedIncrement();
    step.predicted = predicted;
    Eigen::Isometry3d initial = Eigen::Isometry3d::Identity();
    initial.translation() = Eigen::Vector3d(predicted(0), predicted(1), 0.0);
    initial.linear() = Eigen::AngleAxisd(predicted(2), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    // Source: this map; target: the previous one. p_previous = R p_now + T is the rover's motion.
    std::string features_refusal;
    if (options_.source() == proto::TRACKED_FEATURES) {
      step.registration = RegisterCorrespondences(tracked_current_m, tracked_previous_m, options_.correspondences());
      step.from_features = step.registration.accepted;
      if (!step.registration.accepted) features_refusal = step.registration.refusal;
    }
    if (!step.from_features) {
      IcpRegistration registration(options_.registration(), previous_points_, previous_sigma_);
      step.registration = registration.Register(points, initial, sigma);
      if (!features_refusal.empty() && !step.registration.accepted) {
        step.registration.refusal = features_refusal + "; terrain maps: " + step.registration.refusal;
      }
    }
    step.motion = PlanarMotion(step.registration.motion);
    char text[256];
    if (step.registration.accepted) {
      const double scale = options_.vision_covariance_scale();
      Eigen::Matrix3d covariance = scale * step.registration.planar_covariance;
      covariance(0, 0) += options_.vision_sigma_floor_m() * options_.vision_sigma_floor_m();
      covariance(1, 1) += options_.vision_sigma_floor_m() * options_.vision_sigma_floor_m();
      covariance(2, 2) += options_.vision_sigma_floor_rad() * options_.vision_sigma_floor_rad();
      step.update = ekf_.UpdateVision(step.motion, covariance);
      step.fused = step.update.accepted;
      if (step.fused) {
        std::snprintf(text, sizeof(text), "registered %d %s, residual %.1f mm: moved %.3f m, %.2f deg",
                      step.registration.pairs, step.from_features ? "tracked features" : "map pairs",
                      1000.0 * step.registration.residual_m,
                      std::hypot(step.motion(0), step.motion(1)), RadToDeg(step.motion(2)));
      } else {
        std::snprintf(text, sizeof(text),
                      "registration disagrees with dead reckoning (chi-square %.1f above %.1f): not fused",
                      step.update.chi2, options_.ekf().chi2_gate());
      }
    } else {
      ekf_.Rebase();
      std::snprintf(text, sizeof(text), "registration refused: %s", step.registration.refusal.c_str());
    }
    step.summary = text;
    if (step.fused) {
      ++accepted_;
    } else {
      ++refused_;
    }
  }
  previous_points_ = std::move(points);
  previous_sigma_ = std::move(sigma);
  has_previous_ = true;
  last_ = step;
  return step;
}

}  // namespace rover

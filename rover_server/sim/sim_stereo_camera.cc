#include "rover_server/sim/sim_stereo_camera.h"

#include <opencv2/core.hpp>

#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/world.h"

namespace rover {

SimStereoCamera::SimStereoCamera(const SimWorld& world, std::shared_ptr<const StereoRenderer> renderer,
                                 PoseSource true_pose, const SimClock& clock)
    : world_(world),
      renderer_(std::move(renderer)),
      true_pose_(std::move(true_pose)),
      clock_(clock),
      resolution_(renderer_->options().capture_full_resolution() ? StereoResolution::kFull
                                                                 : StereoResolution::kSubsampled) {}

StatusOr<StereoFrame> SimStereoCamera::Capture() {
  if (!true_pose_) return Status::Error("simulated stereo camera has no pose source");
  const Pose2 pose = true_pose_();
  if (!pose.IsFinite()) return Status::Error("simulated stereo camera: the rover pose is not finite");
  if (faults_ && faults_->Active(proto::FAULT_CAMERA_DROPOUT)) {
    return Status::Error("camera dropout: the stereo cameras returned no image (injected fault)");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  // A fresh render each time: callers may still hold the previous frame's images.
  StereoRender render;
  const std::uint64_t seed = renderer_->options().noise_seed() * 0x100000001b3ull + frame_++;
  renderer_->Render(PoseOnTerrain(world_, pose), resolution_, seed, &render);
  StereoFrame frame;
  frame.left = render.left.image;
  frame.right = render.right.image;
  frame.stamp_s = clock_.NowS();
  if (faults_ && faults_->Active(proto::FAULT_CAMERA_NOISE)) {
    // Fresh images: the render's own stay clean for the truth.
    cv::RNG rng(seed ^ 0x9e3779b97f4a7c15ull);
    for (cv::Mat* image : {&frame.left, &frame.right}) {
      cv::Mat noise(image->size(), CV_16SC1);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, faults_->options().camera_noise_sigma());
      cv::Mat noisy;
      cv::add(*image, noise, noisy, cv::noArray(), CV_8UC1);
      *image = noisy;
    }
  }
  last_ = std::move(render);
  return frame;
}

std::optional<StereoRender> SimStereoCamera::LastRender() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_;
}

}  // namespace rover

#include "rover_server/behaviors/segment_behavior.h"

#include <cstdio>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/segmentation/interest.h"
#include "rover_server/segmentation/sample_segmenter.h"

namespace rover {
namespace {

std::string Png(const cv::Mat& image) {
  std::vector<unsigned char> png;
  if (image.empty() || !cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, 1})) return {};
  return std::string(png.begin(), png.end());
}

}  // namespace

proto::SegmentResult ToSegmentResult(const Segmentation& seg, const proto::SampleCacheRecord& cache,
                                     double used_fraction, const proto::InterestOptions& interest, bool stage_images) {
  proto::SegmentResult out;
  out.set_ground_edginess(seg.ground_edginess);
  out.set_texture_points(static_cast<std::uint32_t>(seg.texture_points));
  out.set_kept_points(static_cast<std::uint32_t>(seg.kept_points));
  out.set_time_ms(seg.time_ms);
  out.set_workspace_x0_px(static_cast<std::uint32_t>(seg.workspace.x));
  out.set_workspace_y0_px(static_cast<std::uint32_t>(seg.workspace.y));
  out.set_workspace_x1_px(static_cast<std::uint32_t>(seg.workspace.x + seg.workspace.width));
  out.set_workspace_y1_px(static_cast<std::uint32_t>(seg.workspace.y + seg.workspace.height));
  std::vector<SignatureHvd> cached;
  for (const auto& s : cache.samples()) cached.push_back({s.h(), s.v(), s.d()});
  for (const SegmentedBlob& b : seg.blobs) {
    proto::SampleBlob* p = out.add_blobs();
    p->set_number(static_cast<std::uint32_t>(b.number));
    p->set_u_px(b.centroid_px.x());
    p->set_v_px(b.centroid_px.y());
    p->set_area_px(static_cast<std::uint32_t>(b.area_px));
    p->set_h(b.signature[0]);
    p->set_v(b.signature[1]);
    p->set_d(b.signature[2]);
    p->set_min_x_px(static_cast<std::uint32_t>(b.box.x));
    p->set_min_y_px(static_cast<std::uint32_t>(b.box.y));
    p->set_width_px(static_cast<std::uint32_t>(b.box.width));
    p->set_height_px(static_cast<std::uint32_t>(b.box.height));
    p->set_located(b.located);
    if (b.verdict != BlobVerdict::kSample) p->set_not_located_reason(b.reason);
    if (b.located) {
      p->set_right_u_px(b.right_px.x());
      p->set_right_v_px(b.right_px.y());
      p->mutable_p_rover_m()->set_x(b.p_rover_m.x());
      p->mutable_p_rover_m()->set_y(b.p_rover_m.y());
      p->mutable_p_rover_m()->set_z(b.p_rover_m.z());
      p->set_diameter_m(b.diameter_m);
      p->set_volume_m3(b.volume_m3);
    }
    if (b.verdict == BlobVerdict::kSample) {
      const double value = AcquireInterest(b.signature, cached, used_fraction, interest);
      p->set_interest(value);
      p->set_interesting(WorthAcquiring(value, interest));
    }
  }
  if (stage_images) {
    out.set_texture_points_png(Png(seg.stages.texture_points));
    out.set_edges_png(Png(seg.stages.binary_edges));
    out.set_kept_points_png(Png(seg.stages.kept_points));
    cv::Mat labels8;
    seg.stages.labels.convertTo(labels8, CV_8U);  // blob numbers, saturating past 255
    out.set_blobs_png(Png(labels8));
  }
  return out;
}

Outcome SegmentBehavior::Run(BehaviorContext& context) {
  if (!context.perception) {
    return Outcome::Failed(proto::REASON_HARDWARE_FAULT, "no calibrated stereo cameras: perception is not configured");
  }
  context.report_progress(0.0);
  auto look = context.perception->Look(*context.hardware, *context.state, context.publisher);
  if (!look.ok()) return Outcome::Failed(proto::REASON_HARDWARE_FAULT, look.status().message());
  context.report_progress(0.5);
  auto view = context.perception->SegmentLatest();
  if (!view.ok()) return Outcome::Failed(proto::REASON_NOT_ACHIEVED, "segmentation: " + view.status().message());
  const Segmentation& seg = *view->segmentation;

  proto::SampleCacheRecord cache;
  double used = 0.0;
  if (arm_ && arm_->controller) {
    cache = arm_->controller->cache().record();
    used = arm_->controller->cache().fraction_full();
  }
  Outcome out;
  out.segment_result = ToSegmentResult(seg, cache, used, context.perception->interest_options(), stage_images_);
  out.segment_result.set_frame_id(view->frame_id);
  out.has_segment_result = true;

  std::string text = "frame " + std::to_string(view->frame_id) + ": ";
  int samples = 0;
  for (proto::SampleBlob& b : *out.segment_result.mutable_blobs()) {
    if (!b.not_located_reason().empty()) continue;
    ++samples;
    if (arm_) {
      proto::CachedSampleRecord details;
      details.set_h(b.h());
      details.set_v(b.v());
      details.set_d(b.d());
      details.set_area_px(b.area_px());
      details.set_volume_m3(b.volume_m3());
      details.set_diameter_m(b.diameter_m());
      if (context.hardware->clock) details.set_found_time_s(context.hardware->clock->NowS());
      const Eigen::Vector3d p(b.p_rover_m().x(), b.p_rover_m().y(), b.p_rover_m().z());
      b.set_catalog_id(arm_->catalog.Add(p, b.diameter_m(), view->pose, details));
    }
    char line[200];
    std::snprintf(line, sizeof(line), "%sblob %u%s at (%.3f, %.3f, %.3f) m, %.1f cm, interest %.2f%s", samples > 1 ? "; " : "",
                  b.number(), b.catalog_id() ? (" = sample " + std::to_string(b.catalog_id())).c_str() : "",
                  b.p_rover_m().x(), b.p_rover_m().y(), b.p_rover_m().z(), 100 * b.diameter_m(), b.interest(),
                  b.interesting() ? " (worth acquiring)" : "");
    text += line;
  }
  const int others = out.segment_result.blobs_size() - samples;
  if (samples == 0) text += "no sample in the workspace";
  if (others > 0) text += " (" + std::to_string(others) + " other blob(s): not collectable or not located)";
  out.state = proto::ACK_COMPLETED;
  out.message = text;
  return out;
}

}  // namespace rover

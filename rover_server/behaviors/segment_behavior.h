#pragma once

#include "proto/segmentation.pb.h"
#include "rover_server/behaviors/behavior.h"

namespace rover {

struct ArmServices;
struct Segmentation;

// The `segment` command (thesis 3.5): a look (the pair published as usual), then the workspace
// segmented for samples. Each collectable blob located in 3-D gets its interest against the cache
// (eq. 3.27) and, when the rover has an arm, is designated under a sample id a routine can name.
// The blobs and the stages' images come back in the final ack. No sample is never a failure: the
// command completes and says so. Bad images (black, saturated, untextured) fail with the reason.
class SegmentBehavior : public Behavior {
 public:
  SegmentBehavior(ArmServices* arm, bool stage_images) : arm_(arm), stage_images_(stage_images) {}
  std::string Name() const override { return "segment"; }
  Outcome Run(BehaviorContext& context) override;

 private:
  ArmServices* arm_;  // may be null: no designation, interest against an empty cache
  bool stage_images_;
};

// The wire form of a segmentation: every blob (samples first-class, the rest with why), the stage
// images as PNG when asked. Interest is filled in for the samples against `cache` (its signatures
// and used fraction).
proto::SegmentResult ToSegmentResult(const Segmentation& segmentation, const proto::SampleCacheRecord& cache,
                                     double used_fraction, const proto::InterestOptions& interest,
                                     bool stage_images);

}  // namespace rover

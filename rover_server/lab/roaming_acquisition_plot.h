#pragma once

#include <string>

#include "common/status/status.h"

namespace rover {

class SimSkyCamera;
class SimWorld;
struct RoamingAcquisitionRun;

// Like thesis fig. 4.13: the yard from the sky camera with the rover's true path (white), its
// estimate (green), the start, and every sample-module attempt where the sample really was (its
// rover-frame position placed by the true pose): a filled circle for an acquisition, a cross for a
// failure. Samples picked up are gone from
// the yard the camera renders.
Status WriteAcquisitionPlot(const SimSkyCamera& sky, const SimWorld& world, const RoamingAcquisitionRun& run,
                            const std::string& title, const std::string& png_path);

}  // namespace rover

#include "rover_server/ground_truth/sky_image_source.h"

#include <filesystem>

#include "rover_server/ground_truth/sky_calibration.h"

namespace rover {

StatusOr<SkyImageSource> MakeSkyImageSource(SkyCameraInterface* sky, const std::string& calibration_path,
                                            const std::string& deploy_dir) {
  std::filesystem::path path(calibration_path);
  if (path.is_relative()) path = std::filesystem::path(deploy_dir) / path;
  auto calibration = ReadSkyCalibration(path.string());
  if (!calibration.ok()) return calibration.status();
  return SkyImageSource([sky, calibration = *calibration](double t) -> std::optional<proto::SkyImage> {
    if (!sky) return std::nullopt;
    auto image = sky->Capture();
    if (!image.ok()) return std::nullopt;
    return MakeSkyImage(calibration, *image, t);
  });
}

}  // namespace rover

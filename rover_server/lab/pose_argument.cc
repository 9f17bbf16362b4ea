#include "rover_server/lab/pose_argument.h"

#include <cctype>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace rover {

StatusOr<Pose2> ParsePoseArgument(const std::string& flag, const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      const double v = std::stod(item, &used);
      while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      values.push_back(v);
    } catch (const std::exception&) {
      return Status::Error(flag + " '" + text + "': '" + item + "' is not a number (expected x_m,y_m,yaw_deg)");
    }
  }
  if (values.size() != 3 || (!text.empty() && text.back() == ',')) {
    return Status::Error(flag + " '" + text + "': expected three numbers x_m,y_m,yaw_deg");
  }
  return Pose2{values[0], values[1], DegToRad(values[2])};
}

}  // namespace rover

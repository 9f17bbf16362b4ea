#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/status/status.h"

namespace rover {

// Reads the vertices of a PLY file (ASCII, binary little- or big-endian): their x, y and z, as
// float or double; every other property and element is skipped. A missing file, a header that is
// not PLY, a vertex element without x, y and z, no vertices, fewer bytes or numbers than the
// header announces, or a coordinate that is not finite is an error naming the file and the problem.
StatusOr<std::vector<Eigen::Vector3f>> ReadPlyVertices(const std::string& path);

// Writes points as an ASCII PLY (x y z floats).
Status WritePlyVertices(const std::string& path, const std::vector<Eigen::Vector3f>& points);

}  // namespace rover

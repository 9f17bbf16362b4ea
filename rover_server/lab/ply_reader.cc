#include "rover_server/lab/ply_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace rover {
namespace {

enum class Format { kAscii, kBinaryLittle, kBinaryBig };

struct Property {
  std::string name, type;
  bool list = false;
  std::string count_type;  // for lists
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> properties;
};

int TypeSize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "float" || type == "int32" || type == "uint32" || type == "float32") return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

double Decode(const char* bytes, const std::string& type, bool swap) {
  char b[8];
  const int n = TypeSize(type);
  for (int i = 0; i < n; ++i) b[i] = swap ? bytes[n - 1 - i] : bytes[i];
  if (type == "float" || type == "float32") { float v; std::memcpy(&v, b, 4); return v; }
  if (type == "double" || type == "float64") { double v; std::memcpy(&v, b, 8); return v; }
  if (type == "char" || type == "int8") return static_cast<std::int8_t>(b[0]);
  if (type == "uchar" || type == "uint8") return static_cast<std::uint8_t>(b[0]);
  if (type == "short" || type == "int16") { std::int16_t v; std::memcpy(&v, b, 2); return v; }
  if (type == "ushort" || type == "uint16") { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
  if (type == "int" || type == "int32") { std::int32_t v; std::memcpy(&v, b, 4); return v; }
  std::uint32_t v;
  std::memcpy(&v, b, 4);
  return v;
}

}  // namespace

StatusOr<std::vector<Eigen::Vector3f>> ReadPlyVertices(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Error(path + ": cannot open");
  auto fail = [&](const std::string& why) { return Status::Error(path + ": " + why); };
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) return fail("not a PLY file (no 'ply' magic line)");
  Format format = Format::kAscii;
  std::vector<Element> elements;
  bool header_done = false, have_format = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      std::string name;
      words >> name;
      if (name == "ascii") format = Format::kAscii;
      else if (name == "binary_little_endian") format = Format::kBinaryLittle;
      else if (name == "binary_big_endian") format = Format::kBinaryBig;
      else return fail("unknown format '" + name + "'");
      have_format = true;
    } else if (keyword == "element") {
      Element e;
      long long count = -1;
      words >> e.name >> count;
      if (count < 0) return fail("element '" + e.name + "' has no count");
      e.count = static_cast<std::size_t>(count);
      elements.push_back(e);
    } else if (keyword == "property") {
      if (elements.empty()) return fail("a property before any element");
      Property p;
      std::string type;
      words >> type;
      if (type == "list") {
        p.list = true;
        words >> p.count_type >> p.type >> p.name;
        if (!TypeSize(p.count_type) || !TypeSize(p.type)) return fail("unknown list type in '" + line + "'");
        if (p.count_type.find("float") != std::string::npos || p.count_type == "double") {
          return fail("a list's length must be an integer type in '" + line + "'");
        }
      } else {
        p.type = type;
        words >> p.name;
        if (!TypeSize(p.type)) return fail("unknown property type '" + type + "'");
      }
      elements.back().properties.push_back(p);
    } else if (keyword == "end_header") {
      header_done = true;
      break;
    }
  }
  if (!header_done) return fail("the header never ends (no end_header)");
  if (!have_format) return fail("the header has no format line");

  // What is left of the file bounds what the header may make us reserve: a count is only a claim.
  const std::streampos body_start = in.tellg();
  in.seekg(0, std::ios::end);
  const std::size_t body_bytes = static_cast<std::size_t>(std::max<std::streamoff>(in.tellg() - body_start, 0));
  in.seekg(body_start);

  std::vector<Eigen::Vector3f> points;
  const bool swap = format == Format::kBinaryBig;
  for (const Element& e : elements) {
    if (e.properties.empty()) continue;  // nothing to read, however large its count
    int ix = -1, iy = -1, iz = -1;
    for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
      if (e.properties[k].name == "x") ix = k;
      if (e.properties[k].name == "y") iy = k;
      if (e.properties[k].name == "z") iz = k;
    }
    const bool vertex = e.name == "vertex";
    if (vertex && (ix < 0 || iy < 0 || iz < 0)) return fail("the vertex element lacks x, y or z");
    if (vertex) points.reserve(std::min(e.count, body_bytes));
    std::vector<double> values(e.properties.size());
    for (std::size_t i = 0; i < e.count; ++i) {
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (format == Format::kAscii) {
          if (p.list) {
            long long n = 0;
            if (!(in >> n) || n < 0) return fail("truncated: element '" + e.name + "' " + std::to_string(i));
            double skip;
            for (long long m = 0; m < n; ++m) {
              if (!(in >> skip)) return fail("truncated: element '" + e.name + "' " + std::to_string(i));
            }
          } else if (!(in >> values[k])) {
            return fail("truncated or not a number: " + e.name + " " + std::to_string(i) + " of " + std::to_string(e.count));
          }
        } else {
          char bytes[8];
          if (p.list) {
            if (!in.read(bytes, TypeSize(p.count_type))) return fail("truncated: element '" + e.name + "'");
            const double n = Decode(bytes, p.count_type, swap);
            if (n < 0) return fail("a negative list length");
            in.ignore(static_cast<std::streamsize>(n) * TypeSize(p.type));
          } else {
            if (!in.read(bytes, TypeSize(p.type))) {
              return fail("truncated: " + e.name + " " + std::to_string(i) + " of " + std::to_string(e.count));
            }
            values[k] = Decode(bytes, p.type, swap);
          }
        }
      }
      if (vertex) {
        const Eigen::Vector3d p(values[ix], values[iy], values[iz]);
        // Beyond float's range the conversion is undefined; NaN would reach registration.
        if (!p.allFinite() || p.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max()) {
          return fail("vertex " + std::to_string(i) + " has a non-finite or out-of-range coordinate");
        }
        points.push_back(p.cast<float>());
      }
    }
    if (vertex) break;  // the vertices are all we need
  }
  if (points.empty()) return fail("holds no vertices");
  return points;
}

Status WritePlyVertices(const std::string& path, const std::vector<Eigen::Vector3f>& points) {
  std::ofstream out(path);
  if (!out) return Status::Error("cannot write " + path);
  out << "ply\nformat ascii 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const Eigen::Vector3f& p : points) out << p.x() << " " << p.y() << " " << p.z() << "\n";
  return out ? Status::Ok() : Status::Error("cannot write " + path);
}

}  // namespace rover

// PLY clouds for rover_lab register: ASCII and binary read alike; missing, truncated and empty
// files are errors that name the file and the problem.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "rover_server/lab/ply_reader.h"

namespace rover {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("ply_reader_test_" + name)).string();
}

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

TEST(PlyReaderTest, AsciiWithExtraPropertiesAndFaces) {
  const std::string path = TempPath("ascii.ply");
  WriteText(path,
            "ply\nformat ascii 1.0\ncomment x\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n1 2 3 255\n4 5 6 0\n3 0 1 1\n");
  auto points = ReadPlyVertices(path);
  ASSERT_TRUE(points.ok()) << points.status().message();
  ASSERT_EQ(points->size(), 2u);
  EXPECT_FLOAT_EQ((*points)[1].z(), 6.0f);
}

TEST(PlyReaderTest, BinaryLittleEndianDoubles) {
  const std::string path = TempPath("binary.ply");
  std::string text = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
                     "property double z\nend_header\n";
  const double values[6] = {0.5, -1.0, 2.0, 3.0, 4.0, 5.25};
  text.append(reinterpret_cast<const char*>(values), sizeof(values));
  WriteText(path, text);
  auto points = ReadPlyVertices(path);
  ASSERT_TRUE(points.ok()) << points.status().message();
  ASSERT_EQ(points->size(), 2u);
  EXPECT_FLOAT_EQ((*points)[0].x(), 0.5f);
  EXPECT_FLOAT_EQ((*points)[1].z(), 5.25f);
}

TEST(PlyReaderTest, RoundTripsWhatItWrites) {
  const std::string path = TempPath("round.ply");
  ASSERT_TRUE(WritePlyVertices(path, {{1, 2, 3}, {-0.5f, 0.25f, 9}}).ok());
  auto points = ReadPlyVertices(path);
  ASSERT_TRUE(points.ok());
  EXPECT_EQ(points->size(), 2u);
  EXPECT_FLOAT_EQ((*points)[1].x(), -0.5f);
}

TEST(PlyReaderTest, MissingTruncatedEmptyAndForeignFilesAreNamedErrors) {
  EXPECT_NE(ReadPlyVertices(TempPath("absent.ply")).status().message().find("cannot open"), std::string::npos);
  const std::string truncated = TempPath("truncated.ply");
  WriteText(truncated, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                       "end_header\n1 2 3\n4 5\n");
  auto t = ReadPlyVertices(truncated);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("truncated"), std::string::npos) << t.status().message();
  EXPECT_NE(t.status().message().find(truncated), std::string::npos);
  const std::string binary_short = TempPath("binary_short.ply");
  WriteText(binary_short, "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                          "property float z\nend_header\n1234");
  EXPECT_FALSE(ReadPlyVertices(binary_short).ok());
  const std::string empty = TempPath("empty.ply");
  WriteText(empty, "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
                   "end_header\n");
  EXPECT_NE(ReadPlyVertices(empty).status().message().find("no vertices"), std::string::npos);
  const std::string foreign = TempPath("foreign.ply");
  WriteText(foreign, "OFF\n3 1 0\n");
  EXPECT_NE(ReadPlyVertices(foreign).status().message().find("not a PLY"), std::string::npos);
  const std::string no_z = TempPath("no_z.ply");
  WriteText(no_z, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
  EXPECT_NE(ReadPlyVertices(no_z).status().message().find("lacks"), std::string::npos);
}

}  // namespace
}  // namespace rover

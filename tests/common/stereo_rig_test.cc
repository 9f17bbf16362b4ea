#include "common/camera/stereo_rig.h"

#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>

namespace rover {
namespace {

StereoRig MakeRig() {
  DistortionCoefficients d;
  d.k1 = -0.2;
  d.k2 = 0.021;
  d.p1 = 1e-4;
  StereoRig rig;
  rig.left = *CameraModel::FromHorizontalFov(512, 486, 120.0, d, 2.0, -1.0);
  d.p2 = -2e-4;
  rig.right = *CameraModel::FromHorizontalFov(512, 486, 119.0, d, -1.5, 0.5);
  rig.R_right_left = Eigen::AngleAxisd(0.01, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  rig.T_right_left_m = Eigen::Vector3d(-0.1, 0.001, -0.002);
  rig.T_rover_leftcam.translation() = Eigen::Vector3d(0.28, 0.05, 0.35);
  rig.T_rover_leftcam.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return rig;
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + name + "_" + std::to_string(::getpid()) + ".yml";
}

TEST(StereoRigTest, YamlRoundTripKeepsEveryParameter) {
  const StereoRig rig = MakeRig();
  const std::string path = TempPath("rig");
  ASSERT_TRUE(WriteStereoRigYaml(rig, path).ok());
  StatusOr<StereoRig> read = ReadStereoRigYaml(path);
  ASSERT_TRUE(read.ok()) << read.status().message();
  for (auto [a, b] : {std::pair{&rig.left, &read->left}, std::pair{&rig.right, &read->right}}) {
    EXPECT_EQ(a->width(), b->width());
    EXPECT_EQ(a->height(), b->height());
    EXPECT_NEAR((a->K() - b->K()).norm(), 0.0, 1e-9);
    EXPECT_DOUBLE_EQ(a->distortion().k1, b->distortion().k1);
    EXPECT_DOUBLE_EQ(a->distortion().k2, b->distortion().k2);
    EXPECT_DOUBLE_EQ(a->distortion().p1, b->distortion().p1);
    EXPECT_DOUBLE_EQ(a->distortion().p2, b->distortion().p2);
    EXPECT_DOUBLE_EQ(a->distortion().k3, b->distortion().k3);
  }
  EXPECT_NEAR((rig.R_right_left - read->R_right_left).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rig.T_right_left_m - read->T_right_left_m).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rig.T_rover_leftcam.matrix() - read->T_rover_leftcam.matrix()).norm(), 0.0, 1e-12);
  std::remove(path.c_str());
}

TEST(StereoRigTest, MissingKeyIsNamed) {
  const std::string path = TempPath("missing");
  {
    std::ofstream out(path);
    out << "%YAML:1.0\n---\nimage_width: 512\nimage_height: 486\n"
           "M1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 250., 0., 255.5, 0., 250., 242.5, 0., "
           "0., 1. ]\n";
  }
  StatusOr<StereoRig> read = ReadStereoRigYaml(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("'D1'"), std::string::npos) << read.status().message();
  std::remove(path.c_str());
  EXPECT_FALSE(ReadStereoRigYaml(path).ok());
}

// The input on which OpenCV's own parser looped forever (tests/fuzz/corpus/calibration_yaml/
// glued_document_markers.yml): refused before OpenCV sees it, with the line.
TEST(StereoRigTest, ADocumentMarkerGluedToAKeyIsRefusedWithItsLine) {
  const std::string path = TempPath("markers");
  {
    std::ofstream out(path);
    out << "%YAML:1.0\n----imag2_widtAML:1.0\n----imag2_width-ime_widthh-ime_width: ]\n";
  }
  StatusOr<StereoRig> read = ReadStereoRigYaml(path);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("line 2"), std::string::npos) << read.status().message();
  EXPECT_NE(read.status().message().find("document marker"), std::string::npos) << read.status().message();
  std::remove(path.c_str());
}

TEST(StereoRigTest, EpipolarConstraintHoldsForProjectedPoints) {
  StereoRig rig = MakeRig();
  const Eigen::Matrix3d e = rig.Essential(), f = rig.Fundamental();
  for (const Eigen::Vector3d& p_left : {Eigen::Vector3d(0.3, 0.2, 1.5), Eigen::Vector3d(-0.7, 0.4, 0.8)}) {
    const Eigen::Vector3d p_right = rig.R_right_left * p_left + rig.T_right_left_m;
    EXPECT_NEAR((p_right / p_right.z()).dot(e * (p_left / p_left.z())), 0.0, 1e-12);
    // F acts on the pinhole (undistorted) pixels.
    const Eigen::Vector3d m_left = rig.left.K() * (p_left / p_left.z());
    const Eigen::Vector3d m_right = rig.right.K() * (p_right / p_right.z());
    EXPECT_NEAR(m_right.dot(f * m_left) / (m_right.norm() * (f * m_left).norm()), 0.0, 1e-12);
  }
}

TEST(StereoRigTest, MountOfRightCameraFollowsRT) {
  const StereoRig rig = MakeRig();
  const Eigen::Vector3d p_rover(1.2, -0.3, 0.1);
  const Eigen::Vector3d p_left = rig.T_rover_leftcam.inverse() * p_rover;
  const Eigen::Vector3d p_right = rig.T_rover_rightcam().inverse() * p_rover;
  EXPECT_NEAR((p_right - (rig.R_right_left * p_left + rig.T_right_left_m)).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace rover

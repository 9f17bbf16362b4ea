// `rover_lab calibrate` on real photographs (OpenCV's 9x6 stereo chessboard set, tests/data) and
// on bad input; the robust fundamental matrix from matches.
#include "rover_server/lab/calibrate_command.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/camera/stereo_rig.h"
#include "rover_server/calibration/stereo_calibration.h"

namespace rover {
namespace {

const std::string kData = std::string(ROVER_TEST_DATA_DIR) + "/opencv-stereo-chessboard";

int RunCalibrate(std::vector<std::string> args) {
  CLI::App app;
  app.require_subcommand(1);
  AddCalibrateCommand(app);
  args.insert(args.begin(), "calibrate");
  std::reverse(args.begin(), args.end());
  try {
    app.parse(args);
  } catch (const CLI::Error& e) {
    return e.get_exit_code();
  }
  return 0;
}

std::string Out(const std::string& name) {
  const std::string path = ::testing::TempDir() + "calibrate_" + name + ".yml";
  std::filesystem::remove(path);
  return path;
}

TEST(CalibrateCommandTest, RealChessboardPhotosCalibrateBelowHalfAPixel) {
  const std::string out = Out("real");
  ASSERT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", kData + "/left[0-9]*.jpg", "--right",
                          kData + "/right[0-9]*.jpg", "--out", out}),
            0);
  StatusOr<StereoRig> rig = ReadStereoRigYaml(out);
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_EQ(rig->left.width(), 640);
  cv::FileStorage fs(out, cv::FileStorage::READ);
  const double rms = fs["rms_px"], epipolar = fs["epipolar_error_px"];
  const int used = fs["views_used"];
  std::printf("real set: rms %.4f px, epipolar %.4f px, %d views used\n", rms, epipolar, used);
  EXPECT_LT(rms, 0.5);
  EXPECT_LT(epipolar, 1.0);
  EXPECT_GE(used, 10);
  for (const char* key : {"M1", "D1", "M2", "D2", "R", "T", "E", "F", "R1", "R2", "P1", "P2", "Q"}) {
    EXPECT_FALSE(fs[key].empty()) << key;
  }
  // Squares of 25 mm give the set's baseline in metres; the cameras are a few centimetres apart.
  EXPECT_GT(rig->baseline_m(), 0.05);
  EXPECT_LT(rig->baseline_m(), 0.12);
}

// The issue's real sets have "some views blurred or partly out of frame". The same photos, with
// two pairs blurred past detection (a hand-held shake), one with a mild blur that detection
// survives, and two with the board slid half out of one camera's frame: the procedure keeps the
// good views, drops the rest with a reason, and the figures stay inside the bounds.
TEST(CalibrateCommandTest, BlurredAndCroppedViewsAreDroppedAndTheRestStillCalibrate) {
  const std::string dir = ::testing::TempDir() + "calibrate_degraded";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  StatusOr<std::vector<StereoViewFiles>> files = PairImageFiles(kData + "/left[0-9]*.jpg", kData + "/right[0-9]*.jpg");
  ASSERT_TRUE(files.ok());
  ASSERT_GE(files->size(), 13u);
  for (std::size_t i = 0; i < files->size(); ++i) {
    cv::Mat left = cv::imread((*files)[i].left_path), right = cv::imread((*files)[i].right_path);
    ASSERT_FALSE(left.empty() || right.empty());
    if (i < 2) {  // motion blur: a 25-pixel horizontal smear on both sides
      const cv::Mat kernel = cv::Mat::ones(1, 25, CV_32F) / 25.0f;
      cv::filter2D(left, left, -1, kernel);
      cv::filter2D(right, right, -1, kernel);
    } else if (i == 2) {  // slightly out of focus
      cv::GaussianBlur(left, left, cv::Size(0, 0), 1.2);
      cv::GaussianBlur(right, right, cv::Size(0, 0), 1.2);
    } else if (i < 5) {  // the board slides half out of the right camera's frame
      const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, right.cols * 0.45, 0, 1, 0);
      cv::warpAffine(right, right, shift, right.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(90));
    }
    char name[32];
    std::snprintf(name, sizeof(name), "%02zu.png", i);
    ASSERT_TRUE(cv::imwrite(dir + "/left" + name, left));
    ASSERT_TRUE(cv::imwrite(dir + "/right" + name, right));
  }
  const std::string out = Out("degraded");
  ASSERT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", dir + "/left*.png", "--right",
                          dir + "/right*.png", "--out", out}),
            0);
  cv::FileStorage fs(out, cv::FileStorage::READ);
  const double rms = fs["rms_px"], epipolar = fs["epipolar_error_px"];
  const int used = fs["views_used"], rejected = fs["views_rejected"];
  std::printf("degraded set: rms %.4f px, epipolar %.4f px, %d used, %d rejected\n", rms, epipolar, used, rejected);
  EXPECT_LT(rms, 0.5);
  EXPECT_LT(epipolar, 1.0);
  EXPECT_GE(used, 8);
  EXPECT_LE(used, static_cast<int>(files->size()) - 4);  // the smeared and the cut-off pairs are out
  EXPECT_GE(rejected, 4);
}

TEST(CalibrateCommandTest, RationalModelWritesEightCoefficientsThatReadBack) {
  const std::string out = Out("rational");
  ASSERT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", kData + "/left[0-9]*.jpg", "--right",
                          kData + "/right[0-9]*.jpg", "--out", out, "--model", "rational"}),
            0);
  cv::FileStorage fs(out, cv::FileStorage::READ);
  cv::Mat d1;
  fs["D1"] >> d1;
  EXPECT_EQ(d1.total(), 8u);
  EXPECT_TRUE(ReadStereoRigYaml(out).ok());
}

TEST(CalibrateCommandTest, BadInputExitsTwoAndWritesNothing) {
  const std::string out = Out("bad");
  const std::string left = kData + "/left[0-9]*.jpg", right = kData + "/right[0-9]*.jpg";
  // No such files.
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", "/no/such/*.png", "--right", right, "--out", out}), 2);
  // Different counts (left.jpg has no partner among right0*).
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", kData + "/left*.jpg", "--right",
                          kData + "/right0*.jpg", "--out", out}),
            2);
  // Inconsistent sizes: left.jpg / right.jpg are 612x459 among 640x480 views.
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", kData + "/left*.jpg", "--right",
                          kData + "/right*.jpg", "--out", out}),
            2);
  // A pattern that is not in the images: too few views.
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:7x5:0.025", "--left", kData + "/left0[1-3].jpg", "--right",
                          kData + "/right0[1-3].jpg", "--out", out, "--min-views", "3"}),
            2);
  // Too few pairs at all.
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", kData + "/left0[1-2].jpg", "--right",
                          kData + "/right0[1-2].jpg", "--out", out}),
            2);
  // Malformed pattern and model.
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9by6:0.025", "--left", left, "--right", right, "--out", out}), 2);
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", left, "--right", right, "--out", out,
                          "--model", "fisheye9"}),
            2);
  // A mount file with a key missing.
  const std::string broken = ::testing::TempDir() + "calibrate_broken.yml";
  std::ofstream(broken) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n";
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", left, "--right", right, "--out", out,
                          "--mount-from", broken}),
            2);
  // An output folder that does not exist.
  EXPECT_EQ(RunCalibrate({"--pattern", "chessboard:9x6:0.025", "--left", left, "--right", right, "--out",
                          "/no/such/dir/calib.yml"}),
            2);
  EXPECT_FALSE(std::filesystem::exists(out));
  for (const auto& entry : std::filesystem::directory_iterator(::testing::TempDir())) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  }
}

TEST(CalibrateCommandTest, ErrorsNameTheFile) {
  const Status s = DetectStereoViews({{kData + "/left01.jpg", kData + "/left.jpg"}},
                                     *ParseCalibrationPattern("chessboard:9x6:0.025"),
                                     DefaultStereoCalibrationOptions(), nullptr)
                       .status();
  EXPECT_NE(s.message().find("left.jpg"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("612x459"), std::string::npos) << s.message();
}

// Thesis 3.1.4: F from matches in the scene. The real set's corner matches (raw pixels of a mild
// lens), a tenth of them scrambled: the robust estimate finds the wrong ones and agrees with
// the right ones to well under a pixel.
TEST(CalibrateCommandTest, FundamentalFromMatchesRejectsWrongMatches) {
  StatusOr<std::vector<StereoViewFiles>> files = PairImageFiles(kData + "/left0[1-6].jpg", kData + "/right0[1-6].jpg");
  ASSERT_TRUE(files.ok());
  StatusOr<std::vector<StereoViewDetection>> views = DetectStereoViews(
      *files, *ParseCalibrationPattern("chessboard:9x6:0.025"), DefaultStereoCalibrationOptions(), nullptr);
  ASSERT_TRUE(views.ok());
  std::vector<cv::Point2f> left, right;
  for (const auto& v : *views) {
    if (!v.left || !v.right) continue;
    left.insert(left.end(), v.left->begin(), v.left->end());
    right.insert(right.end(), v.right->begin(), v.right->end());
  }
  ASSERT_GT(left.size(), 200u);
  std::mt19937 rng(5);
  std::vector<bool> scrambled(left.size(), false);
  std::uniform_real_distribution<float> shift(15.0f, 60.0f);
  for (std::size_t i = 0; i < left.size(); i += 10) {
    right[i].y += (i % 20 == 0 ? 1.0f : -1.0f) * shift(rng);
    scrambled[i] = true;
  }
  StatusOr<FundamentalFromMatches> f = EstimateFundamental(left, right, 1.0);
  ASSERT_TRUE(f.ok()) << f.status().message();
  int caught = 0, scrambled_count = 0, good_rejected = 0;
  for (std::size_t i = 0; i < left.size(); ++i) {
    if (scrambled[i]) {
      ++scrambled_count;
      caught += !f->inlier[i];
    } else {
      good_rejected += !f->inlier[i];
    }
  }
  std::printf("F from %zu matches: %d inliers, %.3f px rms; %d of %d wrong matches rejected, %d right ones\n",
              left.size(), f->inliers, f->rms_px, caught, scrambled_count, good_rejected);
  EXPECT_EQ(caught, scrambled_count);
  EXPECT_LT(good_rejected, static_cast<int>(left.size() / 20));
  EXPECT_LT(f->rms_px, 0.5);
}

}  // namespace
}  // namespace rover

// The console's segmentation and sample views (thesis 3.5, figs. 3.18-3.24): the stages drawn on
// the left image in their colours, a click on a blob designating it at its centroid, every
// designated sample listed, marked on the map and in the image, picked again for a routine, and
// the cache panel filling from the telemetry after an acquire, close-up and all. Against a
// loopback server over the simulated yard; every wait bounded. Saves the screenshot of the docs.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <thread>

#include <QApplication>
#include <QBuffer>
#include <QCheckBox>
#include <QImage>
#include <QMouseEvent>
#include <QPainter>
#include <QSurfaceFormat>
#include <QTabWidget>
#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>

#include "ground_station/gui/cache_panel.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/main_window.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/routines_panel.h"
#include "ground_station/gui/sample_book.h"
#include "ground_station/gui/sample_list.h"
#include "ground_station/gui/samples_panel.h"
#include "ground_station/gui/segmentation_overlay.h"
#include "ground_station/gui/stereo_view.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"

namespace rover {
namespace {

using gui::SegmentationOverlay;

bool ProcessUntil(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 20);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

std::string Png(const QImage& image) {
  QByteArray bytes;
  QBuffer buffer(&bytes);
  buffer.open(QIODevice::WriteOnly);
  image.save(&buffer, "PNG");
  return bytes.toStdString();
}

QImage Grey(int w, int h) {
  QImage image(w, h, QImage::Format_Grayscale8);
  image.fill(0);
  return image;
}

double ColorDistance(QRgb a, const QColor& b) {
  return std::sqrt(std::pow(qRed(a) - b.red(), 2) + std::pow(qGreen(a) - b.green(), 2) + std::pow(qBlue(a) - b.blue(), 2));
}

// A 64x48 result: texture points in a band, edges in a column, kept points in a square, one blob
// (number 1, a 6x6 square at 20-25 x 10-15) offered, one (number 2, at 40-43 x 30-33) refused.
proto::SegmentResult Synthetic() {
  QImage texture = Grey(64, 48), edges = Grey(64, 48), kept = Grey(64, 48), labels = Grey(64, 48);
  for (int x = 0; x < 64; x += 2) texture.scanLine(5)[x] = 255;
  for (int y = 0; y < 48; ++y) edges.scanLine(y)[50] = 255;
  for (int y = 10; y < 16; ++y)
    for (int x = 20; x < 26; ++x) kept.scanLine(y)[x] = 255, labels.scanLine(y)[x] = 1;
  for (int y = 30; y < 34; ++y)
    for (int x = 40; x < 44; ++x) labels.scanLine(y)[x] = 2;
  proto::SegmentResult r;
  r.set_frame_id(7);
  r.set_texture_points_png(Png(texture));
  r.set_edges_png(Png(edges));
  r.set_kept_points_png(Png(kept));
  r.set_blobs_png(Png(labels));
  r.set_workspace_x0_px(2);
  r.set_workspace_y0_px(2);
  r.set_workspace_x1_px(60);
  r.set_workspace_y1_px(44);
  proto::SampleBlob* a = r.add_blobs();
  a->set_number(1);
  a->set_u_px(22.5);
  a->set_v_px(12.5);
  a->set_min_x_px(20), a->set_min_y_px(10), a->set_width_px(6), a->set_height_px(6);
  a->set_located(true);
  a->set_catalog_id(4);
  proto::SampleBlob* b = r.add_blobs();
  b->set_number(2);
  b->set_u_px(41.5);
  b->set_v_px(31.5);
  b->set_min_x_px(40), b->set_min_y_px(30), b->set_width_px(4), b->set_height_px(4);
  b->set_not_located_reason("too small");
  return r;
}

// Paints the chosen stages on a mid-grey 64x48 image, at scale 1.
QImage Painted(const SegmentationOverlay& overlay, unsigned stages) {
  QImage left(64, 48, QImage::Format_Grayscale8);
  left.fill(128);
  QImage out = left.convertToFormat(QImage::Format_RGB32);
  QPainter painter(&out);
  overlay.Paint(painter, left, stages);
  painter.end();
  return out;
}

TEST(SegmentationOverlayTest, DrawsEachChosenStageWhereItIsAndOnlyThose) {
  SegmentationOverlay overlay;
  QString error;
  ASSERT_TRUE(overlay.Set(Synthetic(), &error)) << error.toStdString();
  const unsigned all = SegmentationOverlay::kTexturePoints | SegmentationOverlay::kEdges |
                       SegmentationOverlay::kKeptPoints | SegmentationOverlay::kBlobs;
  const QImage shown = Painted(overlay, all);
  // Each stage's pixel leans to its colour; plain ground stays grey.
  auto leans = [](QRgb seen, const QColor& towards) {
    return ColorDistance(seen, towards) < ColorDistance(qRgb(128, 128, 128), towards) - 40;
  };
  EXPECT_TRUE(leans(shown.pixel(10, 5), SegmentationOverlay::TextureColor())) << std::hex << shown.pixel(10, 5);
  // (Pixels clear of the blobs' centre crosses and number boxes.)
  EXPECT_TRUE(leans(shown.pixel(50, 46), SegmentationOverlay::EdgeColor())) << std::hex << shown.pixel(50, 46);
  EXPECT_TRUE(leans(shown.pixel(21, 14), SegmentationOverlay::KeptColor())) << std::hex << shown.pixel(21, 14);
  EXPECT_EQ(shown.pixel(10, 30), qRgb(128, 128, 128));
  // The blobs' outlines: red for the offered one, magenta for the refused one.
  EXPECT_LT(ColorDistance(shown.pixel(20, 10), SegmentationOverlay::OfferedBlobColor()), 30) << std::hex << shown.pixel(20, 10);
  EXPECT_LT(ColorDistance(shown.pixel(40, 33), SegmentationOverlay::RefusedBlobColor()), 30) << std::hex << shown.pixel(40, 33);
  // Kept points alone: no texture, no edges, no outline.
  const QImage kept = Painted(overlay, SegmentationOverlay::kKeptPoints);
  EXPECT_EQ(kept.pixel(10, 5), qRgb(128, 128, 128));
  EXPECT_EQ(kept.pixel(50, 46), qRgb(128, 128, 128));
  EXPECT_EQ(kept.pixel(40, 33), qRgb(128, 128, 128));
  EXPECT_TRUE(leans(kept.pixel(21, 14), SegmentationOverlay::KeptColor()));
}

TEST(SegmentationOverlayTest, FindsTheBlobUnderAPixelAndRefusesUnreadableStages) {
  SegmentationOverlay overlay;
  QString error;
  ASSERT_TRUE(overlay.Set(Synthetic(), &error));
  ASSERT_TRUE(overlay.BlobAt(21, 11).has_value());
  EXPECT_EQ(overlay.BlobAt(21, 11)->number(), 1u);
  EXPECT_EQ(overlay.BlobAt(43, 30)->number(), 2u);
  EXPECT_FALSE(overlay.BlobAt(10, 40).has_value());
  EXPECT_FALSE(overlay.BlobAt(std::nan(""), 11).has_value());
  // The raw edges: the segmenter's |dx| + |dy|.
  QImage step = Grey(8, 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 4; x < 8; ++x) step.scanLine(y)[x] = 100;
  const QImage raw = SegmentationOverlay::RawEdges(step);
  EXPECT_EQ(raw.constScanLine(2)[3], 100);
  EXPECT_EQ(raw.constScanLine(2)[1], 0);
  EXPECT_EQ(raw.constScanLine(2)[5], 0);

  proto::SegmentResult bad = Synthetic();
  bad.set_edges_png("not a png");
  EXPECT_FALSE(overlay.Set(bad, &error));
  EXPECT_NE(error.indexOf("edges"), -1) << error.toStdString();
  EXPECT_TRUE(overlay.empty());
  EXPECT_FALSE(overlay.BlobAt(21, 11).has_value());
  proto::SegmentResult other_size = Synthetic();
  other_size.set_kept_points_png(Png(Grey(32, 48)));
  EXPECT_FALSE(overlay.Set(other_size, &error));
  EXPECT_NE(error.indexOf("32x48"), -1) << error.toStdString();
  proto::SegmentResult none;
  EXPECT_FALSE(overlay.Set(none, &error));
}

void Click(QWidget* widget, const QPointF& at) {
  QMouseEvent press(QEvent::MouseButtonPress, at, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QMouseEvent release(QEvent::MouseButtonRelease, at, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(widget, &press);
  QApplication::sendEvent(widget, &release);
}

// The rover at (0.5, 3.0) facing east; two small stones in the arm's workspace, 0.5 m ahead and
// 12 cm apart across it, and a large rock off to the left for the scene.
std::string SampleYard() {
  const std::string path = ::testing::TempDir() + "/console_samples.textproto";
  std::ofstream out(path);
  out << "name: \"console_samples\"\nsize_x_m: 6\nsize_y_m: 5\nbase_softness: 0.3\nstart_x_m: 0.5\nstart_y_m: 3.0\n"
      << "sun { azimuth_deg: 140 elevation_deg: 50 }\n"
      << "rocks { id: 5 x_m: 1.0 y_m: 3.07 radius_x_m: 0.02 radius_y_m: 0.018 radius_z_m: 0.014 embed_m: 0.003 sample: true }\n"
      << "rocks { id: 6 x_m: 0.98 y_m: 2.95 radius_x_m: 0.022 radius_y_m: 0.02 radius_z_m: 0.015 embed_m: 0.003 sample: true }\n"
      << "rocks { id: 7 x_m: 1.9 y_m: 3.8 radius_x_m: 0.2 radius_y_m: 0.16 radius_z_m: 0.12 embed_m: 0.02 }\n";
  return path;
}

proto::RoverConfig SampleConfig() {
  proto::RoverConfig c = testing::TestConfig();
  c.mutable_sim()->set_world_file(SampleYard());
  return c;
}

TEST(SampleViewsTest, SegmentsDesignatesByBlobListsPicksAndFillsTheCache) {
  testing::LoopbackServer server(SampleConfig());
  gui::MainWindow window("127.0.0.1", server.port());
  window.resize(1560, 1080);
  window.show();
  ASSERT_TRUE(ProcessUntil([&] { return window.link()->IsCommander(); }, 10.0));
  std::optional<proto::CommandAck> segmented;
  QObject::connect(window.link(), &gui::LinkBridge::ackReceived, [&](const proto::CommandAck& a) {
    if (a.state() == proto::ACK_COMPLETED && a.has_segment_result()) segmented = a;
  });
  struct Sent {
    quint64 frame;
    double u, v;
  };
  std::optional<Sent> sent;
  QObject::connect(window.stereo_view(), &gui::StereoView::leftImageClicked,
                   [&](quint64 f, double u, double v) { sent = Sent{f, u, v}; });

  // Segment from the panel: the result's stages are drawn over the left image of its frame.
  proto::Command segment;
  segment.mutable_segment();
  const quint32 sequence = window.routines()->Request(segment, "segment");
  ASSERT_NE(sequence, 0u);
  ASSERT_TRUE(ProcessUntil([&] { return window.routines()->StateOf(sequence) == "COMPLETED"; }, 30.0))
      << window.routines()->StateOf(sequence).toStdString();
  ASSERT_TRUE(segmented.has_value());
  ASSERT_TRUE(ProcessUntil([&] { return window.stereo_view()->showing_segmentation(); }, 10.0));
  const proto::SegmentResult& result = segmented->segment_result();
  int offered = 0;
  for (const auto& b : result.blobs()) offered += b.catalog_id() != 0;
  ASSERT_EQ(offered, 2) << segmented->message();
  window.stereo_view()->findChild<QCheckBox*>()->setChecked(false);  // the terrain map's points off

  // Each offered blob's outline shows red at its edge in the left label; without the blobs stage
  // it does not.
  const proto::SampleBlob blob = result.blobs(0);
  gui::StereoView* stereo = window.stereo_view();
  auto outline_red = [&] {
    const QImage label = stereo->left_label()->grab().toImage();
    int red = 0;
    for (std::uint32_t x = blob.min_x_px(); x < blob.min_x_px() + blob.width_px(); ++x) {
      for (std::uint32_t y = blob.min_y_px(); y < blob.min_y_px() + blob.height_px(); ++y) {
        const std::optional<QPointF> at = stereo->LeftImageToLabel(x, y);
        if (at && ColorDistance(label.pixel(at->toPoint()), SegmentationOverlay::OfferedBlobColor()) < 60) ++red;
      }
    }
    return red;
  };
  EXPECT_GT(outline_red(), 4);
  const unsigned stages = stereo->stages();
  stereo->SetStages(stages & ~SegmentationOverlay::kBlobs);
  EXPECT_EQ(outline_red(), 0);
  stereo->SetStages(stages);

  // The segmented samples are listed and drawn on the map where the telemetry puts them.
  ASSERT_TRUE(ProcessUntil([&] { return window.samples_panel()->list()->row_count() == 2; }, 10.0));
  ASSERT_TRUE(ProcessUntil([&] { return window.map_view()->sample_count() == 2; }, 10.0));
  {
    const QImage map = window.map_view()->grab().toImage();
    const std::optional<gui::KnownSample> s = window.sample_book()->Find(blob.catalog_id());
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(s->record.found_world_m().x(), 0.5 + blob.p_rover_m().x(), 0.02);
    const QPointF at = window.map_view()->ToWidget(s->record.found_world_m().x(), s->record.found_world_m().y());
    EXPECT_LT(ColorDistance(map.pixel(at.toPoint()), gui::MapView::SampleColor()), 40) << std::hex << map.pixel(at.toPoint());
  }

  // A click on the blob off its centroid designates the blob at its centroid.
  const std::optional<QPointF> corner = stereo->LeftImageToLabel(blob.min_x_px() + 1, blob.min_y_px() + 1);
  ASSERT_TRUE(corner.has_value());
  const int rows = window.routines()->row_count();
  Click(stereo->left_label(), *corner);
  ASSERT_EQ(window.routines()->row_count(), rows + 1) << "the click sent no designation";
  ASSERT_TRUE(sent.has_value());
  EXPECT_EQ(sent->frame, result.frame_id());
  EXPECT_DOUBLE_EQ(sent->u, blob.u_px());
  EXPECT_DOUBLE_EQ(sent->v, blob.v_px());
  ASSERT_TRUE(ProcessUntil([&] { return window.samples_panel()->list()->row_count() == 3; }, 10.0));
  const quint32 clicked = window.routines()->selected_sample();
  EXPECT_GT(clicked, blob.catalog_id());
  EXPECT_EQ(window.samples_panel()->list()->picked(), clicked);

  // Every designated sample stays listed; picking an earlier one makes it the routines' sample.
  ASSERT_TRUE(window.samples_panel()->list()->Pick(blob.catalog_id()));
  EXPECT_EQ(window.routines()->selected_sample(), blob.catalog_id());
  EXPECT_NE(window.routines()->selected_sample_text().indexOf("picked"), -1);

  // Image then acquire the picked sample: the cache panel lists it with its signature, area,
  // where found and the close-up, and its gauge fills.
  ASSERT_EQ(window.samples_panel()->cache()->row_count(), 0);
  for (const char* routine : {"image", "acquire"}) {
    proto::Command c;
    proto::ArmTarget* target = std::string(routine) == "image" ? c.mutable_image_sample()->mutable_target()
                                                               : c.mutable_acquire_sample()->mutable_target();
    target->set_sample_id(window.routines()->selected_sample());
    const quint32 s = window.routines()->Request(c, routine);
    ASSERT_TRUE(ProcessUntil([&] { return window.routines()->StateOf(s) == "COMPLETED"; }, 90.0))
        << routine << ": " << window.routines()->StateOf(s).toStdString();
  }
  gui::CachePanel* cache = window.samples_panel()->cache();
  // (A telemetry between the deposit and the record's details lists the sample bare.)
  ASSERT_TRUE(ProcessUntil([&] { return cache->row_count() == 1 && cache->TextAt(0, gui::CachePanel::kArea) != "-"; }, 10.0));
  EXPECT_EQ(cache->TextAt(0, gui::CachePanel::kSample), QString("sample %1").arg(blob.catalog_id()));
  EXPECT_EQ(cache->TextAt(0, gui::CachePanel::kArea).toUInt(), blob.area_px());
  EXPECT_NEAR(cache->TextAt(0, gui::CachePanel::kH).toDouble(), blob.h(), 1e-3);
  EXPECT_GT(cache->TextAt(0, gui::CachePanel::kFilled).toDouble(), 0.0);
  EXPECT_TRUE(cache->HasCloseUpAt(0));
  EXPECT_GT(cache->gauge_fraction(), 0.0);
  EXPECT_NEAR(cache->gauge_fraction(), window.sample_book()->cache().used_m3() / window.sample_book()->cache().volume_m3(), 1e-6);
  EXPECT_NE(cache->gauge_text().indexOf("1 sample"), -1) << cache->gauge_text().toStdString();
  // Cached, it leaves the designated list (two remain) and shows hollow on the map.
  ASSERT_TRUE(ProcessUntil([&] { return window.samples_panel()->list()->row_count() == 2; }, 10.0));

  // A new look of the same scene for the screenshot: the remaining stone's blob and the cache.
  const quint32 again = window.routines()->Request(segment, "segment");
  ASSERT_TRUE(ProcessUntil([&] { return window.routines()->StateOf(again) == "COMPLETED"; }, 30.0));
  ProcessUntil([&] {
    return window.stereo_view()->showing_segmentation() && segmented->sequence() == again &&
           window.samples_panel()->list()->row_count() == 4;
  }, 10.0);
  window.ShowViewTab("Stereo images");
  QApplication::processEvents();
  std::filesystem::create_directories(ROVER_SCREENSHOT_DIR);
  EXPECT_TRUE(window.grab().save(QString(ROVER_SCREENSHOT_DIR) + "/ground_station_segmentation.png"));
}

}  // namespace
}  // namespace rover

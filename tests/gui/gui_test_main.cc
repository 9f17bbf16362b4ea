// The one main of the console tests: VTK's OpenGL format before the QApplication (design.md's
// pitfall), and the test PKI's commander certificate for the console's links to the TLS
// loopback servers.
#include <QApplication>
#include <QSurfaceFormat>
#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>

#include "ground_station/gui/link_bridge.h"
#include "tests/support/test_pki.h"

int main(int argc, char** argv) {
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  rover::gui::LinkBridge::SetTlsFiles(rover::testing::GetTestPki().commander);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// ground_station: the operators' console. Connects to rover_server and keeps reconnecting.
#include <iostream>

#include <QApplication>
#include <QSurfaceFormat>
#include <QTimer>
#include <QVTKOpenGLNativeWidget.h>

#include <CLI/CLI.hpp>

#include "ground_station/gui/main_window.h"
#include "ground_station/link/rover_link.h"

int main(int argc, char** argv) {
  CLI::App app{"ground_station: the operators' console for rover_server"};
  std::string host = "127.0.0.1";
  int port = rover::kDefaultRoverPort;
  std::string screenshot;
  double quit_after_s = 0.0;
  std::string tab;
  app.add_option("--host", host, "rover server host")->capture_default_str();
  app.add_option("--port", port, "rover server port")->check(CLI::Range(1, 65535))->capture_default_str();
  app.add_option("--screenshot", screenshot, "save a PNG of the window just before quitting");
  app.add_option("--quit-after", quit_after_s, "quit after this many seconds (for scripted runs)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--tab", tab, "open this view tab first, e.g. \"Position error\" (scripted screenshots)");
  app.allow_extras();  // Qt's own options (-platform, -display ...)
  CLI11_PARSE(app, argc, argv);

  // VTK's widget needs its surface format set before the application exists.
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication application(argc, argv);
  rover::gui::MainWindow window(QString::fromStdString(host), static_cast<quint16>(port));
  if (!tab.empty() && !window.ShowViewTab(QString::fromStdString(tab))) {
    std::cerr << "ground_station: no view tab \"" << tab << "\"; the tabs are: "
              << window.ViewTabTitles().join(", ").toStdString() << "\n";
    return 2;
  }
  window.show();
  if (quit_after_s > 0.0) {
    QTimer::singleShot(static_cast<int>(quit_after_s * 1000), &window, [&] {
      if (!screenshot.empty()) window.grab().save(QString::fromStdString(screenshot));
      application.quit();
    });
  }
  return application.exec();
}

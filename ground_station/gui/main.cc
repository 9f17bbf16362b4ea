// ground_station: the operators' console. Connects to rover_server and keeps reconnecting.
#include <iostream>

#include <QApplication>
#include <QSurfaceFormat>
#include <QTimer>
#include <QVTKOpenGLNativeWidget.h>

#include <CLI/CLI.hpp>

#include <iostream>

#include "common/net/dev_pki.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/main_window.h"
#include "ground_station/gui/replay_bar.h"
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
  std::string replay;
  double speed = 1.0;
  app.add_option("--replay", replay, "play a mission archive back instead of connecting (docs/archive.md)");
  app.add_option("--speed", speed, "replay: times the recorded pace; the timeline changes it too")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  rover::TlsFiles tls_flags;
  bool plain_tcp = false;
  app.add_option("--ca", tls_flags.ca_file, "CA the rover's certificate must chain to (PEM); docs/security.md");
  app.add_option("--cert", tls_flags.cert_file, "this console's certificate (PEM); the rover takes the role from it");
  app.add_option("--key", tls_flags.key_file, "this console's private key (PEM)");
  app.add_flag("--plain-tcp", plain_tcp, "no TLS: for a server configured with server.tls.plain_tcp on loopback");
  app.allow_extras();  // Qt's own options (-platform, -display ...)
  CLI11_PARSE(app, argc, argv);
  if (replay.empty() && !plain_tcp) {
    // Without files: the development PKI's commander, made on first use.
    auto files = rover::ResolveTlsFiles(tls_flags, "commander", std::cerr);
    if (!files.ok()) {
      std::cerr << "ground_station: " << files.status().message() << "\n";
      return 2;
    }
    rover::gui::LinkBridge::SetTlsFiles(*files);
  }

  // VTK's widget needs its surface format set before the application exists.
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication application(argc, argv);
  std::vector<rover::proto::Envelope> recorded;
  std::vector<std::int64_t> wall_us;
  if (!replay.empty()) {
    auto loaded = rover::gui::ReplayBar::Load(replay, &wall_us);
    if (!loaded.ok()) {
      std::cerr << "ground_station: cannot replay: " << loaded.status().message() << "\n";
      return 1;
    }
    recorded = std::move(loaded).value();
  }
  rover::gui::MainWindow window(QString::fromStdString(host), static_cast<quint16>(port), nullptr, replay.empty());
  if (!replay.empty()) {
    window.setWindowTitle("LSR ground station: replay of " + QString::fromStdString(replay));
    auto* bar = new rover::gui::ReplayBar(std::move(recorded), std::move(wall_us), window.link(), speed);
    window.AddTopBar(bar);
    bar->Play();
  }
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

#pragma once

#include <memory>

#include <QObject>
#include <QString>

#include "ground_station/link/rover_link.h"

namespace rover::gui {

// Owns the console's RoverLink and re-emits what it hears as Qt signals on the GUI thread. The
// link reconnects by itself; the console stays responsive whatever the link does.
// "connected as commander (TLS, CN=commander)": what the console shows of its identity.
std::string IdentityText(const proto::Welcome& welcome);

class LinkBridge : public QObject {
  Q_OBJECT

 public:
  explicit LinkBridge(QObject* parent = nullptr);
  ~LinkBridge() override;

  // The TLS files every link made from now on presents (empty: plain TCP). Set once, before the
  // first ConnectTo.
  static void SetTlsFiles(const TlsFiles& files);

  // Drops any current link and starts a new one to host:port (auto-reconnecting).
  void ConnectTo(const QString& host, quint16 port);
  void Disconnect();

  // Sends a command; returns its sequence number, or 0 with `error` set when not connected.
  quint32 Send(const proto::Command& command, QString* error = nullptr);

  LinkState state() const;
  double SecondsSinceHeard() const;
  proto::Welcome welcome() const;
  bool HasLink() const { return link_ != nullptr; }
  // True while this console holds command authority, as the latest telemetry says (authority can
  // move after the welcome: another client may take it).
  bool IsCommander() const;

  // Emits what a recorded envelope carries, as if the link had heard it (the replay's way into
  // the same views). GUI thread only.
  void Inject(const proto::Envelope& envelope);

 signals:
  void telemetryReceived(const rover::proto::Telemetry& telemetry);
  void eventReceived(const rover::proto::Event& event);
  void ackReceived(const rover::proto::CommandAck& ack);
  void linkStateChanged(rover::LinkState state, const QString& detail);
  void stereoPairReceived(const rover::proto::StereoPair& pair);
  void terrainMapReceived(const rover::proto::TerrainMapData& map);
  void worldMapReceived(const rover::proto::WorldMapData& map);
  void skyImageReceived(const rover::proto::SkyImage& sky);

 private:
  std::unique_ptr<RoverLink> link_;
  quint32 commander_client_id_ = 0;
  bool heard_telemetry_ = false;
};

}  // namespace rover::gui

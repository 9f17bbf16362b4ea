#include "ground_station/gui/link_bridge.h"

#include <QMetaObject>
#include <QPointer>

#include <memory>

namespace rover::gui {

namespace {
TlsFiles& DefaultTlsFiles() {
  static TlsFiles files;
  return files;
}
}  // namespace

void LinkBridge::SetTlsFiles(const TlsFiles& files) { DefaultTlsFiles() = files; }

std::string IdentityText(const proto::Welcome& w) {
  const char* role = w.certificate_role() == proto::ROLE_OBSERVER ? "observer" : "commander";
  return w.tls() ? std::string("connected as ") + role + " (TLS, CN=" + w.peer_identity() + ")"
                 : std::string("connected over plain TCP (no certificate)");
}

LinkBridge::LinkBridge(QObject* parent) : QObject(parent) {
  connect(this, &LinkBridge::telemetryReceived, this, [this](const proto::Telemetry& t) {
    commander_client_id_ = t.commander_client_id();
    heard_telemetry_ = true;
  });
}

bool LinkBridge::IsCommander() const {
  if (!link_ || link_->state() != LinkState::kConnected) return false;
  const proto::Welcome w = link_->welcome();
  return heard_telemetry_ ? commander_client_id_ == w.client_id() : w.role() == proto::ROLE_COMMANDER;
}
LinkBridge::~LinkBridge() { Disconnect(); }

void LinkBridge::ConnectTo(const QString& host, quint16 port) {
  Disconnect();
  LinkOptions options;
  options.host = host.toStdString();
  options.port = port;
  options.client_name = "ground_station";
  options.auto_reconnect = true;
  options.reconnect_delay_s = 1.0;
  options.connect_timeout_s = 3.0;
  options.tls = DefaultTlsFiles();
  link_ = std::make_unique<RoverLink>(options);
  heard_telemetry_ = false;
  // Handlers run on the link's I/O thread; hop to the GUI thread before emitting. The QPointer
  // guards against a bridge destroyed while a hop is in flight.
  QPointer<LinkBridge> self(this);
  link_->OnTelemetry([self](const proto::Telemetry& t) {
    QMetaObject::invokeMethod(self, [self, t] { if (self) emit self->telemetryReceived(t); }, Qt::QueuedConnection);
  });
  link_->OnEvent([self](const proto::Event& e) {
    QMetaObject::invokeMethod(self, [self, e] { if (self) emit self->eventReceived(e); }, Qt::QueuedConnection);
  });
  link_->OnAck([self](const proto::CommandAck& a) {
    QMetaObject::invokeMethod(self, [self, a] { if (self) emit self->ackReceived(a); }, Qt::QueuedConnection);
  });
  link_->OnStateChange([self](LinkState state, const std::string& detail) {
    const QString text = QString::fromStdString(detail);
    QMetaObject::invokeMethod(self, [self, state, text] {
      if (self) emit self->linkStateChanged(state, text);
    }, Qt::QueuedConnection);
  });
  link_->OnData([self](const proto::Envelope& e) {
    // Copy the one body this envelope carries, then hop.
    switch (e.body_case()) {
      case proto::Envelope::kStereoPair: {
        auto pair = std::make_shared<proto::StereoPair>(e.stereo_pair());
        QMetaObject::invokeMethod(self, [self, pair] { if (self) emit self->stereoPairReceived(*pair); }, Qt::QueuedConnection);
        break;
      }
      case proto::Envelope::kTerrainMap: {
        auto map = std::make_shared<proto::TerrainMapData>(e.terrain_map());
        QMetaObject::invokeMethod(self, [self, map] { if (self) emit self->terrainMapReceived(*map); }, Qt::QueuedConnection);
        break;
      }
      case proto::Envelope::kWorldMap: {
        auto map = std::make_shared<proto::WorldMapData>(e.world_map());
        QMetaObject::invokeMethod(self, [self, map] { if (self) emit self->worldMapReceived(*map); }, Qt::QueuedConnection);
        break;
      }
      case proto::Envelope::kSkyImage: {
        auto sky = std::make_shared<proto::SkyImage>(e.sky_image());
        QMetaObject::invokeMethod(self, [self, sky] { if (self) emit self->skyImageReceived(*sky); }, Qt::QueuedConnection);
        break;
      }
      default:
        break;
    }
  });
  link_->Start();
}

void LinkBridge::Disconnect() {
  if (!link_) return;
  link_->Close();
  link_.reset();
  emit linkStateChanged(LinkState::kDisconnected, "disconnected by the operator");
}

quint32 LinkBridge::Send(const proto::Command& command, QString* error) {
  if (!link_) {
    if (error) *error = "not connected";
    return 0;
  }
  StatusOr<std::uint32_t> sequence = link_->Send(command);
  if (!sequence.ok()) {
    if (error) *error = QString::fromStdString(sequence.status().message());
    return 0;
  }
  return *sequence;
}

void LinkBridge::Inject(const proto::Envelope& e) {
  switch (e.body_case()) {
    case proto::Envelope::kTelemetry: emit telemetryReceived(e.telemetry()); break;
    case proto::Envelope::kEvent: emit eventReceived(e.event()); break;
    case proto::Envelope::kAck: emit ackReceived(e.ack()); break;
    case proto::Envelope::kStereoPair: emit stereoPairReceived(e.stereo_pair()); break;
    case proto::Envelope::kTerrainMap: emit terrainMapReceived(e.terrain_map()); break;
    case proto::Envelope::kWorldMap: emit worldMapReceived(e.world_map()); break;
    case proto::Envelope::kSkyImage: emit skyImageReceived(e.sky_image()); break;
    default: break;
  }
}

LinkState LinkBridge::state() const { return link_ ? link_->state() : LinkState::kDisconnected; }
double LinkBridge::SecondsSinceHeard() const { return link_ ? link_->SecondsSinceHeard() : -1.0; }
proto::Welcome LinkBridge::welcome() const { return link_ ? link_->welcome() : proto::Welcome(); }

}  // namespace rover::gui

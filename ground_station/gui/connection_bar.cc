#include "ground_station/gui/connection_bar.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSpinBox>
#include <QTimer>

#include "ground_station/gui/link_bridge.h"

namespace rover::gui {

ConnectionBar::ConnectionBar(LinkBridge* link, const QString& host, quint16 port, QWidget* parent)
    : QWidget(parent), link_(link) {
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(6, 4, 6, 4);
  host_ = new QLineEdit(host);
  host_->setMaximumWidth(180);
  port_ = new QSpinBox;
  port_->setRange(1, 65535);
  port_->setValue(port);
  connect_ = new QPushButton("Connect");
  state_ = new QLabel;
  state_->setMinimumWidth(120);
  heartbeat_ = new QLabel;
  heartbeat_->setMinimumWidth(150);
  role_ = new QLabel;
  layout->addWidget(new QLabel("Rover"));
  layout->addWidget(host_);
  layout->addWidget(new QLabel("port"));
  layout->addWidget(port_);
  layout->addWidget(connect_);
  layout->addSpacing(16);
  layout->addWidget(state_);
  layout->addWidget(heartbeat_);
  layout->addWidget(role_);
  layout->addStretch(1);

  connect(connect_, &QPushButton::clicked, this, &ConnectionBar::ConnectNow);
  connect(link_, &LinkBridge::linkStateChanged, this, [this](LinkState, const QString& detail) {
    state_->setToolTip(detail);
    Refresh();
  });
  // Heartbeat age ticks on its own: a stale link must look stale even when nothing arrives.
  timer_ = new QTimer(this);
  connect(timer_, &QTimer::timeout, this, &ConnectionBar::Refresh);
  timer_->start(250);
  Refresh();
}

void ConnectionBar::ConnectNow() {
  link_->ConnectTo(host_->text().trimmed(), static_cast<quint16>(port_->value()));
  Refresh();
}

QString ConnectionBar::StateText() const { return state_->text(); }

void ConnectionBar::Refresh() {
  const LinkState state = link_->state();
  const char* color = state == LinkState::kConnected ? "#1b7f2a" : state == LinkState::kConnecting ? "#b36b00" : "#b00020";
  state_->setText(LinkStateName(state));
  state_->setStyleSheet(QString("QLabel { color: white; background: %1; padding: 2px 8px; border-radius: 3px; }").arg(color));
  const double age = link_->SecondsSinceHeard();
  heartbeat_->setText(state == LinkState::kConnected && age >= 0
                          ? QString("heartbeat %1 s ago").arg(age, 0, 'f', 1)
                          : QString("heartbeat -"));
  if (state == LinkState::kConnected) {
    const proto::Welcome w = link_->welcome();
    role_->setText(QString("client %1, %2 on '%3'")
                       .arg(w.client_id())
                       .arg(link_->IsCommander() ? "commander" : "observer")
                       .arg(QString::fromStdString(w.server_name())));
  } else {
    role_->setText(link_->HasLink() ? "reconnecting by itself" : "");
  }
  connect_->setText(link_->HasLink() ? "Reconnect" : "Connect");
}

}  // namespace rover::gui

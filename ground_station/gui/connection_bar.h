#pragma once

#include <QWidget>

class QLabel;
class QLineEdit;
class QPushButton;
class QSpinBox;
class QTimer;

namespace rover::gui {

class LinkBridge;

// Host and port, a connect button, the link state and the heartbeat age, and this console's role.
class ConnectionBar : public QWidget {
  Q_OBJECT

 public:
  ConnectionBar(LinkBridge* link, const QString& host, quint16 port, QWidget* parent = nullptr);

  // The text the state label shows, e.g. "connected"; for tests.
  QString StateText() const;

 public slots:
  void ConnectNow();

 private:
  void Refresh();

  LinkBridge* link_;
  QLineEdit* host_;
  QSpinBox* port_;
  QPushButton* connect_;
  QLabel* state_;
  QLabel* heartbeat_;
  QLabel* role_;
  QTimer* timer_;
};

}  // namespace rover::gui

#include "ground_station/gui/trench_panel.h"

#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>

#include "proto/session.pb.h"

namespace rover::gui {
namespace {
QDoubleSpinBox* Spin(const char* name, double lo, double hi, double step, double value, const char* tip) {
  auto* s = new QDoubleSpinBox;
  s->setObjectName(name);
  s->setRange(lo, hi);
  s->setSingleStep(step);
  s->setDecimals(3);
  s->setValue(value);
  s->setSuffix(" m");
  s->setToolTip(tip);
  return s;
}
}  // namespace

TrenchPanel::TrenchPanel(CommandSender send, QWidget* parent) : QWidget(parent), send_(std::move(send)) {
  auto* grid = new QGridLayout(this);
  grid->setContentsMargins(4, 2, 4, 2);
  // Defaults: a 15 cm by 3 cm trench 0.7 m ahead, inside MicroArm-I's workspace on the flat yard.
  x_m_ = Spin("trenchX", 0.0, 2.0, 0.05, 0.7, "the trench's start, forward of the rover's centre");
  y_m_ = Spin("trenchY", -1.0, 1.0, 0.05, 0.0, "the trench's start, to the rover's left");
  length_m_ = Spin("trenchLength", 0.01, 0.25, 0.01, 0.15, "dug from the start towards the arm's base; at most 25 cm");
  depth_m_ = Spin("trenchDepth", 0.005, 0.06, 0.005, 0.03, "below the surface the scoop finds by touch; at most 6 cm");
  dig_ = new QPushButton("Dig");
  dig_->setObjectName("trenchDig");
  dig_->setToolTip("dig the trench with the force-adaptive scoop (dig_trench)");
  progress_ = new QProgressBar;
  progress_->setRange(0, 100);
  progress_->setValue(0);
  result_ = new QLabel("no trench dug yet");
  result_->setWordWrap(true);
  result_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  auto* title = new QLabel("Trench");
  title->setStyleSheet("QLabel { font-weight: bold; }");
  grid->addWidget(title, 0, 0);
  grid->addWidget(new QLabel("start x"), 0, 1);
  grid->addWidget(x_m_, 0, 2);
  grid->addWidget(new QLabel("y"), 0, 3);
  grid->addWidget(y_m_, 0, 4);
  grid->addWidget(new QLabel("length"), 0, 5);
  grid->addWidget(length_m_, 0, 6);
  grid->addWidget(new QLabel("depth"), 0, 7);
  grid->addWidget(depth_m_, 0, 8);
  grid->addWidget(dig_, 0, 9);
  grid->addWidget(progress_, 1, 0, 1, 2);
  grid->addWidget(result_, 1, 2, 1, 8);
  connect(dig_, &QPushButton::clicked, this, [this] { Dig(); });
}

proto::Command TrenchPanel::DigCommand() const {
  proto::Command c;
  proto::DigTrench* t = c.mutable_dig_trench();
  t->set_x_m(x_m_->value());
  t->set_y_m(y_m_->value());
  t->set_length_m(length_m_->value());
  t->set_depth_m(depth_m_->value());
  return c;
}

quint32 TrenchPanel::Dig() {
  if (!send_ || !dig_->isEnabled()) return 0;
  const proto::Command c = DigCommand();
  const proto::DigTrench& t = c.dig_trench();
  const quint32 sequence = send_(c, QString("trench at (%1, %2) m, %3 cm long, %4 cm deep")
                                        .arg(t.x_m(), 0, 'f', 2)
                                        .arg(t.y_m(), 0, 'f', 2)
                                        .arg(100.0 * t.length_m(), 0, 'f', 1)
                                        .arg(100.0 * t.depth_m(), 0, 'f', 1));
  if (sequence != 0) {
    last_dig_ = sequence;
    progress_->setValue(0);
    result_->setText("sent");
    result_->setStyleSheet(QString());
  }
  return sequence;
}

void TrenchPanel::OnAck(const proto::CommandAck& ack) {
  // Only this panel's own dig: acks go to every client, and other trenches show in the routines table.
  if (last_dig_ == 0 || ack.sequence() != last_dig_ || ack.command_name() != "dig_trench") return;
  progress_->setValue(static_cast<int>(std::min<quint32>(ack.progress_pct(), 100)));
  QString text;
  switch (ack.state()) {
    case proto::ACK_QUEUED: text = "queued"; break;
    case proto::ACK_EXECUTING: text = QString("digging: %1").arg(QString::fromStdString(ack.message())); break;
    case proto::ACK_COMPLETED: text = "dug"; break;
    case proto::ACK_FAILED: text = "failed"; break;
    case proto::ACK_CANCELLED: text = "cancelled"; break;
    case proto::ACK_REJECTED: text = "refused"; break;
    default: text = "?"; break;
  }
  const bool final = ack.state() >= proto::ACK_COMPLETED;
  if (final) {
    if (ack.has_arm_result() && ack.arm_result().routine() == "trench") {
      const proto::ArmRoutineResult& r = ack.arm_result();
      text += QString(": %1 cm deep, %2 cm³ in %3 passes, %4 s, peak %5 microstrain")
                  .arg(100.0 * r.trench_depth_m(), 0, 'f', 1)
                  .arg(1e6 * r.trench_volume_m3(), 0, 'f', 0)
                  .arg(r.passes())
                  .arg(r.duration_s(), 0, 'f', 0)
                  .arg(r.peak_microstrain(), 0, 'f', 0);
    }
    if (!ack.message().empty()) text += " (" + QString::fromStdString(ack.message()) + ")";
    if (ack.reason() != proto::REASON_NONE) text += QString(" [%1]").arg(QString::fromStdString(proto::Reason_Name(ack.reason())));
    result_->setStyleSheet(ack.state() == proto::ACK_COMPLETED ? "QLabel { color: rgb(20, 100, 40); }" : "QLabel { color: rgb(170, 30, 30); }");
  }
  result_->setText(text);
}

void TrenchPanel::SetCanCommand(bool can, const QString& why) {
  dig_->setEnabled(can);
  dig_->setToolTip(can ? QString("dig the trench with the force-adaptive scoop (dig_trench)") : why);
}

int TrenchPanel::progress_pct() const { return progress_->value(); }
QString TrenchPanel::result_text() const { return result_->text(); }

}  // namespace rover::gui

#include "ground_station/gui/routines_panel.h"

#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QHeaderView>
#include <QHBoxLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QTableWidget>

#include "ground_station/gui/link_bridge.h"

namespace rover::gui {
namespace {
enum Column { kWho, kCommand, kState, kProgress, kMessage, kColumns };

QString StateName(proto::AckState state) {
  QString name = QString::fromStdString(proto::AckState_Name(state));
  return name.startsWith("ACK_") ? name.mid(4) : name;
}

QColor StateColor(proto::AckState state) {
  switch (state) {
    case proto::ACK_COMPLETED: return QColor(200, 240, 200);
    case proto::ACK_FAILED:
    case proto::ACK_REJECTED: return QColor(250, 200, 200);
    case proto::ACK_CANCELLED: return QColor(240, 230, 190);
    default: return QColor(220, 230, 250);
  }
}
}  // namespace

RoutinesPanel::RoutinesPanel(LinkBridge* link, QWidget* parent) : QWidget(parent), link_(link) {
  auto* layout = new QGridLayout(this);
  distance_m_ = new QDoubleSpinBox;
  distance_m_->setRange(-10.0, 10.0);
  distance_m_->setSingleStep(0.2);
  distance_m_->setValue(0.2);
  distance_m_->setSuffix(" m");
  angle_deg_ = new QDoubleSpinBox;
  angle_deg_->setRange(-360.0, 360.0);
  angle_deg_->setSingleStep(10.0);
  angle_deg_->setValue(10.0);
  angle_deg_->setSuffix(" deg");
  auto* drive = new QPushButton("Drive");
  auto* rotate = new QPushButton("Rotate");
  auto* stop = new QPushButton("STOP");
  stop->setStyleSheet("QPushButton { background: #c62828; color: white; font-weight: bold; padding: 4px 18px; }");
  stop->setToolTip("Stops the rover and cancels every queued command (any client may stop)");
  auto* look = new QPushButton("Look");
  look->setToolTip("Take a stereo pair and build its terrain map");
  auto* take = new QPushButton("Take authority");
  auto* home_arm = new QPushButton("Home arm");
  home_arm->setToolTip("Home MicroArm-I on its IR sensors and stow it");
  auto* segment = new QPushButton("Segment");
  segment->setToolTip("Take a stereo pair and segment the arm's workspace for samples (overlaid on the left image)");
  auto* looks = new QWidget;
  auto* looks_row = new QHBoxLayout(looks);
  looks_row->setContentsMargins(0, 0, 0, 0);
  looks_row->addWidget(look);
  looks_row->addWidget(segment);
  looks_row->addWidget(home_arm);
  looks_row->addWidget(take);
  looks_row->addStretch(1);

  layout->addWidget(new QLabel("Drive"), 0, 0);
  layout->addWidget(distance_m_, 0, 1);
  layout->addWidget(drive, 0, 2);
  layout->addWidget(new QLabel("Rotate (CCW +)"), 0, 3);
  layout->addWidget(angle_deg_, 0, 4);
  layout->addWidget(rotate, 0, 5);
  layout->addWidget(stop, 0, 6);
  layout->addWidget(looks, 1, 0, 1, 7);

  table_ = new QTableWidget(0, kColumns);
  table_->setHorizontalHeaderLabels({"client #seq", "command", "state", "progress", "message"});
  table_->horizontalHeader()->setSectionResizeMode(kMessage, QHeaderView::Stretch);
  table_->verticalHeader()->setVisible(false);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setSelectionMode(QAbstractItemView::NoSelection);
  layout->addWidget(table_, 3, 0, 1, 7);

  // MicroArm-I on the designated sample (click it in the left stereo image).
  sample_label_ = new QLabel("no sample: click one in the left stereo image");
  sample_label_->setWordWrap(true);
  layout->addWidget(sample_label_, 2, 0, 1, 3);
  sample_buttons_ = new QWidget;
  auto* arm_row = new QHBoxLayout(sample_buttons_);
  arm_row->setContentsMargins(0, 0, 0, 0);
  struct ArmButton {
    const char* text;
    const char* tip;
    proto::ArmTarget* (*target)(proto::Command&);
  };
  const ArmButton arm_buttons[] = {
      {"Acquire", "scoop the sample and put it in the cache", [](proto::Command& c) { return c.mutable_acquire_sample()->mutable_target(); }},
      {"Image", "micro-camera close-up (shown in the Micro-camera tab)", [](proto::Command& c) { return c.mutable_image_sample()->mutable_target(); }},
      {"Abrade", "hold the rotary abrader on the rock in its force band", [](proto::Command& c) { return c.mutable_abrade_sample()->mutable_target(); }},
      {"Deploy", "drive over the sample and lower the instrument tray on it", [](proto::Command& c) { return c.mutable_deploy_instrument()->mutable_target(); }},
  };
  for (const ArmButton& b : arm_buttons) {
    auto* button = new QPushButton(b.text);
    button->setToolTip(b.tip);
    arm_row->addWidget(button);
    connect(button, &QPushButton::clicked, this, [this, b] {
      if (selected_sample_ == 0) return;
      proto::Command c;
      b.target(c)->set_sample_id(selected_sample_);
      Request(c, QString("%1 sample %2").arg(QString(b.text).toLower()).arg(selected_sample_));
    });
  }
  arm_row->addStretch(1);
  sample_buttons_->setEnabled(false);
  layout->addWidget(sample_buttons_, 2, 3, 1, 4);

  connect(drive, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_drive_forward()->set_distance_m(distance_m_->value());
    Request(c, QString("drive %1 m").arg(distance_m_->value()));
  });
  connect(rotate, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_rotate()->set_angle_deg(angle_deg_->value());
    Request(c, QString("rotate %1 deg").arg(angle_deg_->value()));
  });
  connect(stop, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_stop();
    Request(c, "stop");
  });
  connect(look, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_look();
    Request(c, "look");
  });
  connect(segment, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_segment();
    Request(c, "segment");
  });
  connect(home_arm, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_home_arm();
    Request(c, "home arm");
  });
  connect(take, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_take_authority()->set_force(true);
    Request(c, "take authority");
  });
  connect(link_, &LinkBridge::ackReceived, this, &RoutinesPanel::OnAck);
}

int RoutinesPanel::row_count() const { return table_->rowCount(); }

quint32 RoutinesPanel::DesignateAt(quint64 frame_id, double u_px, double v_px) {
  proto::Command c;
  proto::StereoClick* click = c.mutable_designate_sample()->mutable_left_click();
  click->set_frame_id(frame_id);
  click->set_u_px(u_px);
  click->set_v_px(v_px);
  return Request(c, QString("designate at (%1, %2) in frame %3").arg(u_px, 0, 'f', 0).arg(v_px, 0, 'f', 0).arg(frame_id));
}

quint32 RoutinesPanel::Request(const proto::Command& command, const QString& description) {
  QString error;
  const quint32 sequence = link_->Send(command, &error);
  if (sequence == 0) {
    emit requestFailed(description + ": " + error);
    return 0;
  }
  RowFor(link_->welcome().client_id(), sequence, description);
  return sequence;
}

int RoutinesPanel::RowFor(quint32 client_id, quint32 sequence, const QString& description) {
  const auto key = std::make_pair(client_id, sequence);
  if (auto it = rows_.find(key); it != rows_.end()) return it->second;
  // Newest first, so the command in progress is where the eye goes.
  table_->insertRow(0);
  for (auto& [k, row] : rows_) ++row;
  rows_[key] = 0;
  table_->setItem(0, kWho, new QTableWidgetItem(QString("%1 #%2").arg(client_id).arg(sequence)));
  table_->setItem(0, kCommand, new QTableWidgetItem(description));
  table_->setItem(0, kState, new QTableWidgetItem("SENT"));
  auto* bar = new QProgressBar;
  bar->setRange(0, 100);
  bar->setValue(0);
  table_->setCellWidget(0, kProgress, bar);
  table_->setItem(0, kMessage, new QTableWidgetItem(""));
  return 0;
}

namespace {
// What an arm routine reported, in a few words after the ack's own sentence.
QString ArmResultSummary(const proto::ArmRoutineResult& r) {
  QString text = QString(" (%1 s").arg(r.duration_s(), 0, 'f', 1);
  if (r.routine() == "acquire") text += QString(", cache %1% full").arg(100.0 * r.cache_fill_fraction(), 0, 'f', 0);
  if (r.routine() == "abrade") text += QString(", %1 N").arg(r.force_n(), 0, 'f', 1);
  if (r.routine() == "trench") {
    text += QString(", %1 cm deep, %2 cm3 in %3 passes")
                .arg(100.0 * r.trench_depth_m(), 0, 'f', 1)
                .arg(1e6 * r.trench_volume_m3(), 0, 'f', 0)
                .arg(r.passes());
  }
  if (r.peak_microstrain() > 0) text += QString(", peak %1 microstrain").arg(r.peak_microstrain(), 0, 'f', 0);
  return text + ")";
}
}  // namespace

void RoutinesPanel::OnAck(const proto::CommandAck& ack) {
  const int row = RowFor(ack.client_id(), ack.sequence(), QString::fromStdString(ack.command_name()));
  if (ack.state() == proto::ACK_COMPLETED && ack.has_arm_result() && ack.arm_result().routine() == "designate_sample" &&
      ack.arm_result().sample_id() != 0) {
    const auto& p = ack.arm_result().target_rover_m();
    SelectSample(ack.arm_result().sample_id(),
                 QString("at (%1, %2, %3) m").arg(p.x_m(), 0, 'f', 3).arg(p.y_m(), 0, 'f', 3).arg(p.z_m(), 0, 'f', 3));
  }
  auto* state = table_->item(row, kState);
  state->setText(StateName(ack.state()));
  state->setBackground(StateColor(ack.state()));
  if (auto* bar = qobject_cast<QProgressBar*>(table_->cellWidget(row, kProgress))) {
    bar->setValue(static_cast<int>(ack.progress_pct()));
  }
  if (!ack.message().empty() || ack.reason() != proto::REASON_NONE || ack.has_arm_result()) {
    QString text = QString::fromStdString(ack.message());
    if (ack.has_arm_result()) text += ArmResultSummary(ack.arm_result());
    if (ack.reason() != proto::REASON_NONE) text += QString(" [%1]").arg(QString::fromStdString(proto::Reason_Name(ack.reason())));
    table_->item(row, kMessage)->setText(text);
  }
}

void RoutinesPanel::SelectSample(quint32 id, const QString& description) {
  if (id == 0) return;
  selected_sample_ = id;
  sample_label_->setText(QString("sample %1 %2").arg(id).arg(description));
  sample_buttons_->setEnabled(true);
  emit sampleSelected(id);
}

QString RoutinesPanel::selected_sample_text() const { return sample_label_->text(); }

QString RoutinesPanel::StateOf(quint32 sequence) const {
  auto it = rows_.find({link_->welcome().client_id(), sequence});
  if (it == rows_.end()) return {};
  return table_->item(it->second, kState)->text();
}

}  // namespace rover::gui

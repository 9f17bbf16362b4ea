#include "ground_station/gui/executive_stage_strip.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <QPainter>
#include <QPainterPath>

namespace rover::gui {
namespace {
// The cycle's stages in the order one step runs them (fig. 3.31, top to bottom).
constexpr std::array<proto::ExecutiveStage, 7> kCycle = {
    proto::EXECUTIVE_STAGE_LOOK,     proto::EXECUTIVE_STAGE_LOCALIZE, proto::EXECUTIVE_STAGE_SEGMENT,
    proto::EXECUTIVE_STAGE_APPROACH, proto::EXECUTIVE_STAGE_SAMPLE,   proto::EXECUTIVE_STAGE_PLAN,
    proto::EXECUTIVE_STAGE_DRIVE};

bool IsSampleStage(proto::ExecutiveStage s) {
  return s == proto::EXECUTIVE_STAGE_SEGMENT || s == proto::EXECUTIVE_STAGE_APPROACH || s == proto::EXECUTIVE_STAGE_SAMPLE;
}
}  // namespace

QString StageName(proto::ExecutiveStage stage) {
  switch (stage) {
    case proto::EXECUTIVE_STAGE_IDLE: return "idle";
    case proto::EXECUTIVE_STAGE_LOOK: return "look";
    case proto::EXECUTIVE_STAGE_LOCALIZE: return "localize";
    case proto::EXECUTIVE_STAGE_SEGMENT: return "segment";
    case proto::EXECUTIVE_STAGE_APPROACH: return "approach";
    case proto::EXECUTIVE_STAGE_SAMPLE: return "sample";
    case proto::EXECUTIVE_STAGE_PLAN: return "plan";
    case proto::EXECUTIVE_STAGE_DRIVE: return "drive";
    case proto::EXECUTIVE_STAGE_RECOVER: return "recover";
    case proto::EXECUTIVE_STAGE_STOPPED: return "stopped";
    default: return QString("stage %1").arg(static_cast<int>(stage));
  }
}

ExecutiveStageStrip::ExecutiveStageStrip(QWidget* parent) : QWidget(parent) {
  setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
  setMinimumHeight(64);
}

void ExecutiveStageStrip::SetStage(proto::ExecutiveStage stage) {
  if (stage == stage_) return;
  stage_ = stage;
  update();
}

void ExecutiveStageStrip::SetSwitches(bool goal, bool sampling) {
  if (goal == goal_ && sampling == sampling_) return;
  goal_ = goal;
  sampling_ = sampling;
  update();
}

QRect ExecutiveStageStrip::BoxOf(proto::ExecutiveStage stage) const {
  // Seven boxes in a row with arrows between; recover under drive (its detour).
  const int n = static_cast<int>(kCycle.size());
  const int gap = 14;
  const int box_w = std::max(40, (width() - 8 - (n - 1) * gap) / n);
  const int box_h = 24;
  for (int i = 0; i < n; ++i) {
    if (kCycle[i] == stage) return QRect(4 + i * (box_w + gap), 4, box_w, box_h);
  }
  if (stage == proto::EXECUTIVE_STAGE_RECOVER) return QRect(4 + (n - 1) * (box_w + gap), 4 + box_h + 18, box_w, box_h);
  return {};
}

void ExecutiveStageStrip::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), palette().window());
  const bool ended = stage_ == proto::EXECUTIVE_STAGE_STOPPED;
  auto label = [&](proto::ExecutiveStage s) {
    if (s == proto::EXECUTIVE_STAGE_PLAN) return goal_ ? QString("plan (flow)") : QString("avoid");
    if (s == proto::EXECUTIVE_STAGE_SAMPLE) return QString("sample");
    return StageName(s);
  };
  auto draw_box = [&](proto::ExecutiveStage s) {
    const QRect r = BoxOf(s);
    const bool current = s == stage_;
    const bool off = IsSampleStage(s) && !sampling_;
    QColor fill = off ? QColor(235, 235, 235) : QColor(225, 235, 250);
    QColor edge = off ? QColor(190, 190, 190) : QColor(90, 110, 150);
    if (current) {
      fill = s == proto::EXECUTIVE_STAGE_RECOVER ? QColor(240, 160, 40) : QColor(40, 150, 70);
      edge = fill.darker(140);
    }
    p.setPen(QPen(edge, current ? 2.5 : 1.0));
    p.setBrush(fill);
    p.drawRoundedRect(r, 4, 4);
    p.setPen(current ? Qt::white : off ? QColor(160, 160, 160) : QColor(30, 40, 60));
    QFont f = font();
    f.setBold(current);
    p.setFont(f);
    p.drawText(r, Qt::AlignCenter, label(s));
  };
  auto arrow = [&](QPointF from, QPointF to) {
    p.setPen(QPen(QColor(90, 90, 90), 1.2));
    p.drawLine(from, to);
    const QPointF d = to - from;
    const double len = std::max(1.0, std::hypot(d.x(), d.y()));
    const QPointF u = d / len, n(-u.y(), u.x());
    QPainterPath head;
    head.moveTo(to);
    head.lineTo(to - 6 * u + 3 * n);
    head.lineTo(to - 6 * u - 3 * n);
    head.closeSubpath();
    p.fillPath(head, QColor(90, 90, 90));
  };
  for (std::size_t i = 0; i + 1 < kCycle.size(); ++i) {
    const QRect a = BoxOf(kCycle[i]), b = BoxOf(kCycle[i + 1]);
    arrow(QPointF(a.right() + 1, a.center().y()), QPointF(b.left() - 1, b.center().y()));
  }
  // Drive back to look: the next step (the loop of fig. 3.31), along the bottom.
  const QRect look = BoxOf(proto::EXECUTIVE_STAGE_LOOK), drive = BoxOf(proto::EXECUTIVE_STAGE_DRIVE);
  const QRect recover = BoxOf(proto::EXECUTIVE_STAGE_RECOVER);
  const int loop_y = look.bottom() + 10;
  p.setPen(QPen(QColor(90, 90, 90), 1.2));
  p.drawLine(QPointF(drive.center().x() - drive.width() / 3.0, drive.bottom() + 1), QPointF(drive.center().x() - drive.width() / 3.0, loop_y));
  p.drawLine(QPointF(drive.center().x() - drive.width() / 3.0, loop_y), QPointF(look.center().x(), loop_y));
  arrow(QPointF(look.center().x(), loop_y), QPointF(look.center().x(), look.bottom() + 1));
  p.setPen(QColor(110, 110, 110));
  p.drawText(QRect(look.right() + 8, loop_y, drive.left() - look.right() - 16, 18), Qt::AlignCenter,
             ended ? QString("run ended") : QString("next step"));
  // Recover: a snag in the drive backs off and tries another heading.
  arrow(QPointF(drive.center().x() + drive.width() / 4.0, drive.bottom() + 1), QPointF(recover.center().x() + recover.width() / 4.0, recover.top() - 1));
  for (proto::ExecutiveStage s : kCycle) draw_box(s);
  draw_box(proto::EXECUTIVE_STAGE_RECOVER);
}

}  // namespace rover::gui

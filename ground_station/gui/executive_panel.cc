#include "ground_station/gui/executive_panel.h"

#include <algorithm>
#include <cmath>

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QRadioButton>
#include <QSpinBox>
#include <QSplitter>
#include <QVBoxLayout>

#include "ground_station/gui/executive_stage_strip.h"
#include "ground_station/gui/executive_step_log.h"
#include "proto/session.pb.h"

namespace rover::gui {
namespace {
QDoubleSpinBox* Spin(const char* name, double lo, double hi, double step, double value, int decimals, const QString& suffix,
                     const QString& zero_text = QString()) {
  auto* s = new QDoubleSpinBox;
  s->setObjectName(name);
  s->setRange(lo, hi);
  s->setSingleStep(step);
  s->setDecimals(decimals);
  s->setValue(value);
  s->setSuffix(suffix);
  if (!zero_text.isEmpty()) s->setSpecialValueText(zero_text);  // shown at the minimum, 0
  return s;
}

QString EndCauseText(proto::AutonomyEndCause cause) {
  switch (cause) {
    case proto::AUTONOMY_END_STEPS_DONE: return "steps done";
    case proto::AUTONOMY_END_TIME_UP: return "time up";
    case proto::AUTONOMY_END_CACHE_FULL: return "cache full";
    case proto::AUTONOMY_END_GOAL_REACHED: return "goal reached";
    case proto::AUTONOMY_END_FAULT: return "fault";
    case proto::AUTONOMY_END_OPERATOR_STOP: return "stopped by the operator";
    case proto::AUTONOMY_END_LINK_LOST: return "link lost";
    default: return QString();
  }
}

// The combo boxes' entries, in the proto's own values.
struct Choice {
  const char* text;
  int value;
};
constexpr Choice kModules[] = {{"server default", proto::SAMPLE_MODULE_DEFAULT}, {"off", proto::SAMPLE_MODULE_OFF},
                               {"acquire", proto::SAMPLE_MODULE_ACQUIRE},        {"image", proto::SAMPLE_MODULE_IMAGE},
                               {"abrade", proto::SAMPLE_MODULE_ABRADE},          {"deploy", proto::SAMPLE_MODULE_DEPLOY}};
constexpr Choice kPlanners[] = {{"server default", proto::PLANNER_DEFAULT}, {"thesis", proto::PLANNER_THESIS},
                                {"improved", proto::PLANNER_IMPROVED}};

QComboBox* Combo(const char* name, const Choice* choices, int n) {
  auto* c = new QComboBox;
  c->setObjectName(name);
  for (int i = 0; i < n; ++i) c->addItem(choices[i].text, choices[i].value);
  return c;
}
}  // namespace

ExecutivePanel::ExecutivePanel(CommandSender send, QWidget* parent) : QWidget(parent), send_(std::move(send)) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addWidget(BuildSwitches());
  layout->addWidget(BuildStatus());
  log_ = new ExecutiveStepLog;
  log_->setObjectName("executiveStepLog");
  auto* log_title = new QLabel("Per-step log (newest first): what the cycle saw, decided and did");
  log_title->setStyleSheet("QLabel { font-weight: bold; }");
  layout->addWidget(log_title);
  layout->addWidget(log_, 1);
  UpdateSwitchStates();
}

QWidget* ExecutivePanel::BuildSwitches() {
  auto* box = new QGroupBox("Executive switches (fig. 3.31)");
  auto* grid = new QGridLayout(box);
  grid->setContentsMargins(6, 4, 6, 4);
  roam_ = new QRadioButton("Roam (reactive avoidance)");
  roam_->setObjectName("executiveRoam");
  goal_ = new QRadioButton("Go to goal (potential flow)");
  goal_->setObjectName("executiveGoal");
  roam_->setChecked(true);
  goal_x_m_ = Spin("executiveGoalX", -50.0, 50.0, 0.1, 0.0, 2, " m");
  goal_y_m_ = Spin("executiveGoalY", -50.0, 50.0, 0.1, 0.0, 2, " m");
  goal_x_m_->setToolTip("the goal's x in the yard: typed, or the map's designated goal");
  goal_y_m_->setToolTip("the goal's y in the yard: typed, or the map's designated goal");
  goal_tolerance_m_ = Spin("executiveGoalTolerance", 0.0, 2.0, 0.05, 0.0, 2, " m", "default (0.3 m)");
  module_ = Combo("executiveModule", kModules, static_cast<int>(std::size(kModules)));
  module_->setCurrentIndex(2);  // acquire: the thesis's first behavior
  module_->setToolTip("what the cycle does with an interesting sample; off: no segmentation");
  max_steps_ = new QSpinBox;
  max_steps_->setObjectName("executiveMaxSteps");
  max_steps_->setRange(0, 2000);
  max_steps_->setSpecialValueText("server default");
  max_steps_->setValue(0);
  max_duration_s_ = Spin("executiveMaxDuration", 0.0, 86400.0, 60.0, 0.0, 0, " s", "no limit");
  interest_threshold_ = Spin("executiveThreshold", 0.0, 100.0, 0.1, 0.0, 2, "", "configured");
  interest_threshold_->setToolTip("eq. 3.27's threshold: a sample at or above it is interesting (thesis: 1.0)");
  beta_ = Spin("executiveBeta", 0.0, 100.0, 0.1, 0.0, 2, "", "configured");
  beta_->setToolTip("eq. 3.27's fall-off of interest with the cache's used fraction");
  planner_ = Combo("executivePlanner", kPlanners, static_cast<int>(std::size(kPlanners)));
  start_ = new QPushButton("Start");
  start_->setObjectName("executiveStart");
  start_->setStyleSheet("QPushButton { font-weight: bold; padding: 3px 16px; }");
  stop_ = new QPushButton("Stop");
  stop_->setObjectName("executiveStop");
  stop_->setToolTip("ends the run after the stage in progress (a safe stop)");
  stop_->setStyleSheet("QPushButton { background: #c62828; color: white; font-weight: bold; padding: 3px 16px; }");

  grid->addWidget(roam_, 0, 0, 1, 2);
  grid->addWidget(goal_, 0, 2, 1, 2);
  grid->addWidget(new QLabel("goal x"), 0, 4);
  grid->addWidget(goal_x_m_, 0, 5);
  grid->addWidget(new QLabel("y"), 0, 6);
  grid->addWidget(goal_y_m_, 0, 7);
  grid->addWidget(new QLabel("sample module"), 1, 0);
  grid->addWidget(module_, 1, 1);
  grid->addWidget(new QLabel("max steps"), 1, 2);
  grid->addWidget(max_steps_, 1, 3);
  grid->addWidget(new QLabel("time limit"), 1, 4);
  grid->addWidget(max_duration_s_, 1, 5);
  grid->addWidget(new QLabel("tolerance"), 1, 6);
  grid->addWidget(goal_tolerance_m_, 1, 7);
  grid->addWidget(new QLabel("interest threshold"), 2, 0);
  grid->addWidget(interest_threshold_, 2, 1);
  grid->addWidget(new QLabel("β"), 2, 2);
  grid->addWidget(beta_, 2, 3);
  grid->addWidget(new QLabel("planner"), 2, 4);
  grid->addWidget(planner_, 2, 5);
  auto* buttons = new QHBoxLayout;
  buttons->addWidget(start_);
  buttons->addWidget(stop_);
  grid->addLayout(buttons, 2, 6, 1, 2);

  connect(start_, &QPushButton::clicked, this, [this] { Start(); });
  connect(stop_, &QPushButton::clicked, this, [this] { Stop(); });
  connect(goal_, &QRadioButton::toggled, this, [this] { UpdateSwitchStates(); });
  connect(module_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { UpdateSwitchStates(); });
  return box;
}

QWidget* ExecutivePanel::BuildStatus() {
  auto* box = new QGroupBox("The cycle now");
  auto* grid = new QGridLayout(box);
  grid->setContentsMargins(6, 4, 6, 4);
  state_ = new QLabel("executive: no status yet");
  state_->setStyleSheet("QLabel { font-weight: bold; }");
  steps_ = new QProgressBar;
  steps_->setObjectName("executiveSteps");
  steps_->setRange(0, 1);
  steps_->setValue(0);
  steps_->setFormat("step %v of %m");
  strip_ = new ExecutiveStageStrip;
  strip_->setObjectName("executiveStageStrip");
  counts_ = new QLabel("attempts 0, successes 0, acquired 0");
  counts_->setWordWrap(true);
  cache_ = new QProgressBar;
  cache_->setObjectName("executiveCache");
  cache_->setRange(0, 1000);
  cache_->setValue(0);
  cache_->setFormat("cache 0% full");
  end_ = new QLabel;
  end_->setWordWrap(true);
  end_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  grid->addWidget(state_, 0, 0);
  grid->addWidget(steps_, 0, 1);
  grid->addWidget(cache_, 0, 2);
  grid->addWidget(strip_, 1, 0, 1, 3);
  grid->addWidget(counts_, 2, 0, 1, 3);
  grid->addWidget(end_, 3, 0, 1, 3);
  grid->setColumnStretch(1, 1);
  grid->setColumnStretch(2, 1);
  return box;
}

void ExecutivePanel::UpdateSwitchStates() {
  const bool goal = goal_->isChecked();
  goal_x_m_->setEnabled(goal);
  goal_y_m_->setEnabled(goal);
  goal_tolerance_m_->setEnabled(goal);
  planner_->setEnabled(goal);
  // Threshold and beta rate samples: meaningless with the module off.
  const bool sampling = module_->currentData().toInt() != proto::SAMPLE_MODULE_OFF;
  interest_threshold_->setEnabled(sampling);
  beta_->setEnabled(sampling);
  if (!heard_running_) strip_->SetSwitches(goal, sampling);
}

proto::Command ExecutivePanel::StartCommand() const {
  proto::Command c;
  proto::AutonomyStart* s = c.mutable_autonomy_start();
  if (goal_->isChecked()) {
    s->mutable_goal()->set_x_m(goal_x_m_->value());
    s->mutable_goal()->set_y_m(goal_y_m_->value());
    s->set_goal_tolerance_m(goal_tolerance_m_->value());
    s->set_planner(static_cast<proto::PlannerChoice>(planner_->currentData().toInt()));
  }
  const auto module = static_cast<proto::SampleModule>(module_->currentData().toInt());
  s->set_module(module);
  s->set_max_steps(static_cast<std::uint32_t>(max_steps_->value()));
  s->set_max_duration_s(max_duration_s_->value());
  if (module != proto::SAMPLE_MODULE_OFF) {
    s->set_interest_threshold(interest_threshold_->value());
    s->set_beta(beta_->value());
  }
  return c;
}

quint32 ExecutivePanel::Start() {
  if (!can_command_ || !send_) return 0;
  const proto::Command c = StartCommand();
  const proto::AutonomyStart& s = c.autonomy_start();
  QString what = s.has_goal() ? QString("autonomy to (%1, %2) m").arg(s.goal().x_m(), 0, 'f', 2).arg(s.goal().y_m(), 0, 'f', 2)
                              : QString("autonomy roam");
  what += QString(", %1").arg(module_->currentText());
  if (s.max_steps() > 0) what += QString(", %1 steps").arg(s.max_steps());
  const quint32 sequence = send_(c, what);
  if (sequence != 0) {
    last_start_ = sequence;
    end_->setText(QString("asked: %1").arg(what));
  }
  return sequence;
}

quint32 ExecutivePanel::Stop() {
  if (!can_command_ || !send_) return 0;
  proto::Command c;
  c.mutable_autonomy_stop();
  return send_(c, "autonomy stop");
}

void ExecutivePanel::SetGoal(double x_m, double y_m) {
  goal_x_m_->setValue(x_m);
  goal_y_m_->setValue(y_m);
}

void ExecutivePanel::SetCanCommand(bool can, const QString& why) {
  can_command_ = can;
  start_->setEnabled(can && !heard_running_);
  stop_->setEnabled(can);
  const QString tip = can ? QString() : why;
  start_->setToolTip(can ? QString("starts the cycle with these switches (autonomy_start)") : tip);
  if (!can) stop_->setToolTip(tip);
}

void ExecutivePanel::OnTelemetry(const proto::Telemetry& t) {
  if (t.has_autonomy()) ShowStatus(t.autonomy());
}

void ExecutivePanel::OnAck(const proto::CommandAck& ack) {
  if (ack.has_autonomy_status()) ShowStatus(ack.autonomy_status());
  // This console's own start refused or failed before any status: say why where the operator looks.
  if (ack.sequence() == last_start_ && last_start_ != 0 && ack.command_name() == "autonomy_start" &&
      (ack.state() == proto::ACK_REJECTED || (ack.state() == proto::ACK_FAILED && !ack.has_autonomy_status()))) {
    QString text = QString("start %1: %2").arg(ack.state() == proto::ACK_REJECTED ? "rejected" : "failed").arg(QString::fromStdString(ack.message()));
    if (ack.reason() != proto::REASON_NONE) text += QString(" [%1]").arg(QString::fromStdString(proto::Reason_Name(ack.reason())));
    end_->setText(text);
    end_->setStyleSheet("QLabel { color: rgb(170, 30, 30); }");
  }
}

void ExecutivePanel::ShowStatus(const proto::AutonomyStatus& s) {
  // A new run: the log starts again (a step count that went back is a new run too).
  if (s.running() && (!heard_running_ || s.step() < last_step_)) log_->Clear();
  heard_running_ = s.running();
  last_step_ = s.step();
  start_->setEnabled(can_command_ && !s.running());

  const proto::AutonomyStart& r = s.request();
  const bool sampling = r.module() != proto::SAMPLE_MODULE_OFF;
  strip_->SetSwitches(r.has_goal(), sampling);
  strip_->SetStage(s.stage());

  QString what = r.has_goal() ? QString("to (%1, %2) m").arg(r.goal().x_m(), 0, 'f', 2).arg(r.goal().y_m(), 0, 'f', 2) : QString("roaming");
  if (s.running()) {
    state_->setText(QString("running, %1: %2").arg(what).arg(StageName(s.stage())));
    state_->setStyleSheet("QLabel { font-weight: bold; color: rgb(20, 120, 40); }");
  } else if (s.end_cause() != proto::AUTONOMY_END_UNSPECIFIED) {
    state_->setText(QString("ended, %1").arg(what));
    state_->setStyleSheet("QLabel { font-weight: bold; }");
  } else {
    state_->setText("idle");
    state_->setStyleSheet("QLabel { font-weight: bold; }");
  }
  const int max_steps = static_cast<int>(std::max<std::uint32_t>(r.max_steps(), 1));
  steps_->setRange(0, max_steps);
  steps_->setValue(static_cast<int>(std::min<std::uint32_t>(s.step(), static_cast<std::uint32_t>(max_steps))));
  steps_->setFormat(r.max_steps() > 0 ? QString("step %1 of %2").arg(s.step()).arg(r.max_steps()) : QString("step %1").arg(s.step()));

  QString counts = QString("sample module %1: attempts %2, successes %3, acquired %4, interesting left %5, uninteresting left %6")
                       .arg(sampling ? QString::fromStdString(proto::SampleModule_Name(r.module())).mid(14).toLower() : QString("off"))
                       .arg(s.attempts())
                       .arg(s.successes())
                       .arg(s.acquired())
                       .arg(s.skipped_interesting())
                       .arg(s.left_uninteresting());
  if (s.cycle_ms_median() > 0 && std::isfinite(s.cycle_ms_median())) counts += QString("; median cycle %1 ms").arg(s.cycle_ms_median(), 0, 'f', 0);
  if (s.collisions() > 0) counts += QString("; %1 collision(s)").arg(s.collisions());
  counts_->setText(counts);

  const double fill = std::isfinite(s.cache_fill()) ? std::clamp(s.cache_fill(), 0.0, 1.0) : 0.0;
  cache_->setValue(static_cast<int>(std::lround(1000.0 * fill)));
  cache_->setFormat(QString("cache %1% full").arg(100.0 * fill, 0, 'f', 0));

  if (s.end_cause() != proto::AUTONOMY_END_UNSPECIFIED) {
    QString text = "ended: " + EndCauseText(s.end_cause());
    if (s.end_cause() == proto::AUTONOMY_END_FAULT && proto::Reason_IsValid(s.end_reason())) {
      text += QString(" [%1]").arg(QString::fromStdString(proto::Reason_Name(static_cast<proto::Reason>(s.end_reason()))));
    }
    if (!s.end_message().empty()) text += ": " + QString::fromStdString(s.end_message());
    end_->setText(text);
    const bool bad = s.end_cause() == proto::AUTONOMY_END_FAULT || s.end_cause() == proto::AUTONOMY_END_LINK_LOST;
    end_->setStyleSheet(bad ? "QLabel { color: rgb(170, 30, 30); }" : "QLabel { color: rgb(20, 100, 40); }");
  } else if (s.running()) {
    end_->setText(s.end_message().empty() ? QString() : QString::fromStdString(s.end_message()));
    end_->setStyleSheet(QString());
  }
  log_->Merge(s.recent_steps());
}

QString ExecutivePanel::state_text() const { return state_->text(); }
QString ExecutivePanel::step_text() const { return steps_->format(); }
int ExecutivePanel::step_value() const { return steps_->value(); }
int ExecutivePanel::step_maximum() const { return steps_->maximum(); }
QString ExecutivePanel::counts_text() const { return counts_->text(); }
QString ExecutivePanel::end_text() const { return end_->text(); }
double ExecutivePanel::cache_fill() const { return cache_->value() / 1000.0; }
proto::ExecutiveStage ExecutivePanel::stage() const { return strip_->stage(); }
bool ExecutivePanel::start_enabled() const { return start_->isEnabled(); }
bool ExecutivePanel::stop_enabled() const { return stop_->isEnabled(); }

}  // namespace rover::gui

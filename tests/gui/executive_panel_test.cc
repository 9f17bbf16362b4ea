// The console's executive panel and trench control, fed by hand: what Start, Stop and Dig send
// for their switches (recorded where the link would send them), what a Telemetry.autonomy and the
// final ack's AutonomyStatus show (step / max, the stage in the cycle's strip, the counts, the
// end cause, the per-step log newest first), the trench's progress and result from its acks, the
// cache gauge from the telemetry alone, and an observer's certificate greying the controls
// against a loopback server; then a real run on a loopback server's sample field, Start to Stop,
// with the panel's screenshot mid-run.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <QApplication>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QPushButton>
#include <QRadioButton>
#include <QSpinBox>
#include <gtest/gtest.h>

#include "ground_station/gui/cache_panel.h"
#include "ground_station/gui/connection_bar.h"
#include "ground_station/gui/executive_panel.h"
#include "ground_station/gui/executive_stage_strip.h"
#include "ground_station/gui/executive_step_log.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/main_window.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/routines_panel.h"
#include "ground_station/gui/samples_panel.h"
#include "ground_station/gui/trench_panel.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"

namespace rover {
namespace {

using gui::ExecutivePanel;
using gui::ExecutiveStepLog;
using gui::TrenchPanel;

bool ProcessUntil(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 20);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// Where a panel's commands would go: kept, with sequences counting from 1.
struct Recorder {
  std::vector<proto::Command> sent;
  gui::CommandSender sender() {
    return [this](const proto::Command& c, const QString&) {
      sent.push_back(c);
      return static_cast<quint32>(sent.size());
    };
  }
};

template <typename T>
T* Child(QWidget& parent, const char* name) {
  T* child = parent.findChild<T*>(name);
  EXPECT_NE(child, nullptr) << name;
  return child;
}

void SelectData(QComboBox* box, int value) {
  const int index = box->findData(value);
  ASSERT_GE(index, 0) << value;
  box->setCurrentIndex(index);
}

proto::ExecutiveStepRecord Step(std::uint32_t n, double x_m) {
  proto::ExecutiveStepRecord r;
  r.set_step(n);
  r.mutable_pose()->set_x_m(x_m);
  r.mutable_pose()->set_y_m(1.5);
  r.set_seen(std::to_string(3 + n) + " blobs, 1 interesting (0.8)");
  r.set_decided(n % 2 ? "acquire sample 4" : "turn 20 deg left, clear 1.5 m");
  r.set_done(n % 2 ? "acquired, cache 12% full" : "drove 0.20 m");
  r.set_compute_ms(100.0 + n);
  return r;
}

// A run in progress: `step` of `max_steps`, in `stage`, the log holding steps first..step.
proto::AutonomyStatus Running(std::uint32_t step, std::uint32_t max_steps, proto::ExecutiveStage stage, std::uint32_t first) {
  proto::AutonomyStatus s;
  s.set_running(true);
  s.mutable_request()->set_module(proto::SAMPLE_MODULE_ACQUIRE);
  s.mutable_request()->set_max_steps(max_steps);
  s.set_step(step);
  s.set_stage(stage);
  s.set_attempts(3);
  s.set_successes(2);
  s.set_acquired(2);
  s.set_skipped_interesting(1);
  s.set_left_uninteresting(7);
  s.set_cache_fill(0.25);
  for (std::uint32_t n = first; n <= step; ++n) *s.add_recent_steps() = Step(n, 0.5 + 0.2 * n);
  return s;
}

TEST(ExecutivePanelTest, StartSendsTheSwitchesGoalOrRoam) {
  Recorder rec;
  ExecutivePanel panel(rec.sender());
  panel.show();
  // A goal (typed, then replaced by the map's designated one), the image module, 50 steps, a
  // 10-minute limit, threshold 0.8, beta 2, the improved planner.
  Child<QRadioButton>(panel, "executiveGoal")->click();
  Child<QDoubleSpinBox>(panel, "executiveGoalX")->setValue(1.0);
  panel.SetGoal(4.25, 2.5);
  SelectData(Child<QComboBox>(panel, "executiveModule"), proto::SAMPLE_MODULE_IMAGE);
  Child<QSpinBox>(panel, "executiveMaxSteps")->setValue(50);
  Child<QDoubleSpinBox>(panel, "executiveMaxDuration")->setValue(600.0);
  Child<QDoubleSpinBox>(panel, "executiveThreshold")->setValue(0.8);
  Child<QDoubleSpinBox>(panel, "executiveBeta")->setValue(2.0);
  SelectData(Child<QComboBox>(panel, "executivePlanner"), proto::PLANNER_IMPROVED);
  Child<QPushButton>(panel, "executiveStart")->click();
  ASSERT_EQ(rec.sent.size(), 1u);
  ASSERT_TRUE(rec.sent[0].has_autonomy_start());
  const proto::AutonomyStart& goal = rec.sent[0].autonomy_start();
  ASSERT_TRUE(goal.has_goal());
  EXPECT_DOUBLE_EQ(goal.goal().x_m(), 4.25);
  EXPECT_DOUBLE_EQ(goal.goal().y_m(), 2.5);
  EXPECT_EQ(goal.module(), proto::SAMPLE_MODULE_IMAGE);
  EXPECT_EQ(goal.max_steps(), 50u);
  EXPECT_DOUBLE_EQ(goal.max_duration_s(), 600.0);
  EXPECT_DOUBLE_EQ(goal.interest_threshold(), 0.8);
  EXPECT_DOUBLE_EQ(goal.beta(), 2.0);
  EXPECT_EQ(goal.planner(), proto::PLANNER_IMPROVED);
  EXPECT_EQ(panel.last_start(), 1u);

  // Roaming with the module off: no goal, no planner, no interest settings; the steps as set.
  Child<QRadioButton>(panel, "executiveRoam")->click();
  SelectData(Child<QComboBox>(panel, "executiveModule"), proto::SAMPLE_MODULE_OFF);
  Child<QSpinBox>(panel, "executiveMaxSteps")->setValue(7);
  Child<QPushButton>(panel, "executiveStart")->click();
  ASSERT_EQ(rec.sent.size(), 2u);
  const proto::AutonomyStart& roam = rec.sent[1].autonomy_start();
  EXPECT_FALSE(roam.has_goal());
  EXPECT_EQ(roam.planner(), proto::PLANNER_DEFAULT);
  EXPECT_EQ(roam.module(), proto::SAMPLE_MODULE_OFF);
  EXPECT_EQ(roam.max_steps(), 7u);
  EXPECT_EQ(roam.interest_threshold(), 0.0);
  EXPECT_EQ(roam.beta(), 0.0);

  // Stop sends autonomy_stop, and nothing else.
  Child<QPushButton>(panel, "executiveStop")->click();
  ASSERT_EQ(rec.sent.size(), 3u);
  EXPECT_EQ(rec.sent[2].kind_case(), proto::Command::kAutonomyStop);
}

TEST(ExecutivePanelTest, AnObserverCannotStartOrStop) {
  Recorder rec;
  ExecutivePanel panel(rec.sender());
  panel.SetCanCommand(false, "observer");
  EXPECT_FALSE(panel.start_enabled());
  EXPECT_FALSE(panel.stop_enabled());
  EXPECT_EQ(panel.Start(), 0u);
  EXPECT_EQ(panel.Stop(), 0u);
  EXPECT_TRUE(rec.sent.empty());
  panel.SetCanCommand(true);
  EXPECT_TRUE(panel.start_enabled());
  EXPECT_NE(panel.Start(), 0u);
}

TEST(ExecutivePanelTest, TelemetryShowsStepStageCountsAndTheLogNewestFirst) {
  Recorder rec;
  ExecutivePanel panel(rec.sender());
  panel.resize(900, 600);
  panel.show();
  proto::Telemetry t;
  *t.mutable_autonomy() = Running(5, 20, proto::EXECUTIVE_STAGE_SEGMENT, 3);
  panel.OnTelemetry(t);
  EXPECT_EQ(panel.step_text(), "step 5 of 20");
  EXPECT_EQ(panel.step_value(), 5);
  EXPECT_EQ(panel.step_maximum(), 20);
  EXPECT_EQ(panel.stage(), proto::EXECUTIVE_STAGE_SEGMENT);
  EXPECT_NE(panel.state_text().indexOf("running"), -1) << panel.state_text().toStdString();
  EXPECT_NE(panel.counts_text().indexOf("attempts 3, successes 2, acquired 2, interesting left 1"), -1)
      << panel.counts_text().toStdString();
  EXPECT_NEAR(panel.cache_fill(), 0.25, 1e-3);
  EXPECT_FALSE(panel.start_enabled()) << "Start stays pressed-in while a run goes on";
  ExecutiveStepLog* log = panel.step_log();
  ASSERT_EQ(log->rowCount(), 3);
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kStep), "5");
  EXPECT_EQ(log->TextAt(2, ExecutiveStepLog::kStep), "3");
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kSeen).toStdString(), Step(5, 0).seen());
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kDecided).toStdString(), Step(5, 0).decided());
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kDone).toStdString(), Step(5, 0).done());
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kComputeMs), "105");
  EXPECT_TRUE(log->TextAt(0, ExecutiveStepLog::kPose).startsWith("(1.50, 1.50)")) << log->TextAt(0, ExecutiveStepLog::kPose).toStdString();

  // The strip fills the current stage's box (green) and not the others.
  {
    const QImage strip = panel.stage_strip()->grab().toImage();
    auto centre = [&](proto::ExecutiveStage s) {
      const QRect box = panel.stage_strip()->BoxOf(s);
      return QColor(strip.pixel(box.center().x(), box.top() + 3));
    };
    const QColor now = centre(proto::EXECUTIVE_STAGE_SEGMENT), other = centre(proto::EXECUTIVE_STAGE_DRIVE);
    EXPECT_TRUE(now.green() > 120 && now.red() < 90) << now.name().toStdString();
    EXPECT_FALSE(other.green() > 120 && other.red() < 90) << other.name().toStdString();
  }

  // The telemetry's log window moves on (steps 4..6): the log keeps 3 and adds 6 on top.
  *t.mutable_autonomy() = Running(6, 20, proto::EXECUTIVE_STAGE_DRIVE, 4);
  panel.OnTelemetry(t);
  EXPECT_EQ(panel.step_text(), "step 6 of 20");
  EXPECT_EQ(panel.stage(), proto::EXECUTIVE_STAGE_DRIVE);
  ASSERT_EQ(log->rowCount(), 4);
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kStep), "6");
  EXPECT_EQ(log->TextAt(3, ExecutiveStepLog::kStep), "3");
  // Earlier steps heard later (a status that carries the whole run) go in below, in order.
  *t.mutable_autonomy() = Running(6, 20, proto::EXECUTIVE_STAGE_DRIVE, 1);
  panel.OnTelemetry(t);
  ASSERT_EQ(log->rowCount(), 6);
  for (int row = 0; row < 6; ++row) EXPECT_EQ(log->TextAt(row, ExecutiveStepLog::kStep), QString::number(6 - row));

  // The final ack's status: the end cause and message; Start is free again.
  proto::CommandAck ack;
  ack.set_sequence(9);
  ack.set_command_name("autonomy_start");
  ack.set_state(proto::ACK_COMPLETED);
  proto::AutonomyStatus* end = ack.mutable_autonomy_status();
  *end = Running(7, 20, proto::EXECUTIVE_STAGE_STOPPED, 5);
  end->set_running(false);
  end->set_end_cause(proto::AUTONOMY_END_GOAL_REACHED);
  end->set_end_message("0.21 m from the goal");
  panel.OnAck(ack);
  EXPECT_EQ(panel.end_text(), "ended: goal reached: 0.21 m from the goal");
  EXPECT_NE(panel.state_text().indexOf("ended"), -1);
  EXPECT_EQ(panel.stage(), proto::EXECUTIVE_STAGE_STOPPED);
  EXPECT_EQ(log->rowCount(), 7);
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kStep), "7");
  EXPECT_TRUE(panel.start_enabled());

  // A fault names the safety monitor's reason.
  end->set_end_cause(proto::AUTONOMY_END_FAULT);
  end->set_end_reason(proto::REASON_NONE);
  end->set_end_message("stuck wheel");
  panel.OnAck(ack);
  EXPECT_EQ(panel.end_text(), "ended: fault [REASON_NONE]: stuck wheel");

  // A new run starts the log again.
  *t.mutable_autonomy() = Running(1, 10, proto::EXECUTIVE_STAGE_LOOK, 1);
  panel.OnTelemetry(t);
  ASSERT_EQ(log->rowCount(), 1);
  EXPECT_EQ(log->TextAt(0, ExecutiveStepLog::kStep), "1");
  EXPECT_EQ(panel.step_text(), "step 1 of 10");
}

TEST(ExecutivePanelTest, ARefusedStartSaysWhy) {
  Recorder rec;
  ExecutivePanel panel(rec.sender());
  const quint32 seq = panel.Start();
  ASSERT_NE(seq, 0u);
  proto::CommandAck ack;
  ack.set_sequence(seq);
  ack.set_command_name("autonomy_start");
  ack.set_state(proto::ACK_REJECTED);
  ack.set_reason(proto::REASON_OUT_OF_RANGE);
  ack.set_message("max_steps 5000 must be in 1..2000");
  panel.OnAck(ack);
  EXPECT_EQ(panel.end_text(), "start rejected: max_steps 5000 must be in 1..2000 [REASON_OUT_OF_RANGE]");
}

TEST(TrenchPanelTest, DigSendsTheFieldsAndShowsProgressAndTheResult) {
  Recorder rec;
  TrenchPanel panel(rec.sender());
  panel.show();
  Child<QDoubleSpinBox>(panel, "trenchX")->setValue(0.65);
  Child<QDoubleSpinBox>(panel, "trenchY")->setValue(-0.1);
  Child<QDoubleSpinBox>(panel, "trenchLength")->setValue(0.12);
  Child<QDoubleSpinBox>(panel, "trenchDepth")->setValue(0.025);
  Child<QPushButton>(panel, "trenchDig")->click();
  ASSERT_EQ(rec.sent.size(), 1u);
  ASSERT_TRUE(rec.sent[0].has_dig_trench());
  const proto::DigTrench& t = rec.sent[0].dig_trench();
  EXPECT_DOUBLE_EQ(t.x_m(), 0.65);
  EXPECT_DOUBLE_EQ(t.y_m(), -0.1);
  EXPECT_DOUBLE_EQ(t.length_m(), 0.12);
  EXPECT_DOUBLE_EQ(t.depth_m(), 0.025);
  // The ranges stop at the rover's default limits (25 cm long, 6 cm deep).
  Child<QDoubleSpinBox>(panel, "trenchDepth")->setValue(0.5);
  EXPECT_DOUBLE_EQ(panel.DigCommand().dig_trench().depth_m(), 0.06);

  proto::CommandAck ack;
  ack.set_sequence(1);
  ack.set_command_name("dig_trench");
  ack.set_state(proto::ACK_EXECUTING);
  ack.set_progress_pct(40);
  ack.set_message("pass 3");
  panel.OnAck(ack);
  EXPECT_EQ(panel.progress_pct(), 40);
  EXPECT_EQ(panel.result_text(), "digging: pass 3");
  // Another command's ack changes nothing.
  proto::CommandAck other = ack;
  other.set_sequence(2);
  other.set_progress_pct(90);
  panel.OnAck(other);
  EXPECT_EQ(panel.progress_pct(), 40);

  ack.set_state(proto::ACK_COMPLETED);
  ack.set_progress_pct(100);
  ack.set_message("");
  proto::ArmRoutineResult* r = ack.mutable_arm_result();
  r->set_routine("trench");
  r->set_trench_depth_m(0.024);
  r->set_trench_volume_m3(110e-6);
  r->set_passes(4);
  r->set_duration_s(96.0);
  r->set_peak_microstrain(181.0);
  panel.OnAck(ack);
  EXPECT_EQ(panel.progress_pct(), 100);
  EXPECT_EQ(panel.result_text(), "dug: 2.4 cm deep, 110 cm³ in 4 passes, 96 s, peak 181 microstrain");
}

// The main window's wiring: Telemetry.autonomy reaches the panel and Telemetry.sample_cache the
// cache gauge, with no ack at all; the map's goal fills the panel's goal fields.
TEST(ExecutivePanelTest, TheConsoleShowsTheExecutiveAndTheCacheFromTelemetryAlone) {
  gui::MainWindow window("127.0.0.1", 0, nullptr, /*connect_now=*/false);
  window.show();
  proto::Envelope e;
  proto::Telemetry* t = e.mutable_telemetry();
  *t->mutable_autonomy() = Running(12, 40, proto::EXECUTIVE_STAGE_PLAN, 10);
  t->mutable_sample_cache()->set_volume_m3(40e-6);
  t->mutable_sample_cache()->set_used_m3(14e-6);
  window.link()->Inject(e);
  EXPECT_EQ(window.executive_panel()->step_text(), "step 12 of 40");
  EXPECT_EQ(window.executive_panel()->stage(), proto::EXECUTIVE_STAGE_PLAN);
  EXPECT_EQ(window.executive_panel()->step_log()->rowCount(), 3);
  EXPECT_NEAR(window.samples_panel()->cache()->gauge_fraction(), 0.35, 1e-6);
  t->mutable_sample_cache()->set_used_m3(30e-6);
  window.link()->Inject(e);
  EXPECT_NEAR(window.samples_panel()->cache()->gauge_fraction(), 0.75, 1e-6);
  window.map_view()->SetGoal(3.5, 2.25);
  EXPECT_DOUBLE_EQ(window.executive_panel()->StartCommand().autonomy_start().goal().x_m(), 0.0)
      << "the mode stays roam: no goal sent";
  Child<QRadioButton>(*window.executive_panel(), "executiveGoal")->click();
  EXPECT_DOUBLE_EQ(window.executive_panel()->StartCommand().autonomy_start().goal().x_m(), 3.5);
  EXPECT_DOUBLE_EQ(window.executive_panel()->StartCommand().autonomy_start().goal().y_m(), 2.25);
}

// Against a loopback server: a console with an observer's certificate has Start, Stop and Dig
// greyed; the commander's has them live.
TEST(ExecutivePanelTest, AnObserversConsoleHasTheControlsGreyed) {
  testing::LoopbackServer server;
  const TlsFiles commander = testing::GetTestPki().commander;
  for (bool observer : {true, false}) {
    gui::LinkBridge::SetTlsFiles(observer ? testing::GetTestPki().observer : commander);
    gui::MainWindow window("127.0.0.1", server.port());
    ASSERT_TRUE(ProcessUntil([&] { return window.connection_bar()->StateText() == "connected"; }, 10.0));
    EXPECT_TRUE(ProcessUntil([&] { return window.executive_panel()->start_enabled() == !observer; }, 5.0))
        << (observer ? "observer" : "commander");
    EXPECT_EQ(window.executive_panel()->stop_enabled(), !observer);
    EXPECT_EQ(Child<QPushButton>(*window.trench_panel(), "trenchDig")->isEnabled(), !observer);
  }
  gui::LinkBridge::SetTlsFiles(commander);
}

// A longer run than the telemetry's log window, fed in by this test: a roam with the acquire module
// at step 23 (the track on the map, the status, the log kept past the telemetry's 20 steps, the
// cache), with the Executive tab up; saved as executive_panel_fed.png.
TEST(ExecutivePanelTest, KeepsTheWholeRunsLogPastTheTelemetrysWindow) {
  gui::MainWindow window("127.0.0.1", 0, nullptr, /*connect_now=*/false);
  window.resize(1500, 1000);
  window.map_view()->SetYardSize(6.0, 6.0);
  ASSERT_TRUE(window.ShowViewTab("Executive"));
  window.show();
  const char* seen[] = {"terrain map 812 points, registered; 4 blobs, none interesting (best 0.42)",
                        "terrain map 760 points, registered; 3 blobs, 1 interesting (1.31)",
                        "terrain map 905 points, registered; 2 blobs, none interesting (best 0.77)",
                        "terrain map 688 points, refused registration; no blobs",
                        "terrain map 842 points, registered; 5 blobs, 1 interesting (1.12)"};
  const char* decided[] = {"roam: free ahead, 1.5 m clear", "acquire sample 7 (in the workspace)",
                           "roam: rock ahead, turn 30 deg left", "roam: free ahead, 1.5 m clear",
                           "approach sample 9: 0.42 m, outside the workspace"};
  const char* done[] = {"drove 0.20 m", "acquired sample 7, 6 mm, cache 21% full", "turned 30 deg, drove 0.20 m",
                        "drove 0.20 m", "approached 0.24 m; segmenting again"};
  proto::AutonomyStatus status;
  status.set_running(true);
  status.mutable_request()->set_module(proto::SAMPLE_MODULE_ACQUIRE);
  status.mutable_request()->set_max_steps(60);
  status.mutable_request()->set_interest_threshold(1.0);
  status.mutable_request()->set_beta(1.0);
  double x = 1.0, y = 1.2, yaw = 0.5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> turn(-0.25, 0.25), ms(140.0, 260.0);
  for (std::uint32_t n = 1; n <= 23; ++n) {
    x += 0.2 * std::cos(yaw), y += 0.2 * std::sin(yaw);
    yaw += turn(rng);
    if (x > 4.8 || y > 4.8) yaw += 1.2;
    proto::ExecutiveStepRecord* r = status.add_recent_steps();
    r->set_step(n);
    r->mutable_pose()->set_x_m(x);
    r->mutable_pose()->set_y_m(y);
    r->mutable_pose()->set_yaw_rad(yaw);
    r->set_seen(seen[n % 5]);
    r->set_decided(decided[n % 5]);
    r->set_done(done[n % 5]);
    r->set_compute_ms(ms(rng));
    // The telemetry carries the last 20 steps (ExecutiveOptions.log_length); the panel keeps the run.
    if (status.recent_steps_size() > 20) status.mutable_recent_steps()->DeleteSubrange(0, 1);
    proto::Envelope e;
    proto::Telemetry* t = e.mutable_telemetry();
    t->set_rover_time_s(30.0 * n);
    t->mutable_estimate()->set_x_m(x);
    t->mutable_estimate()->set_y_m(y);
    t->mutable_estimate()->set_yaw_rad(yaw);
    status.set_step(n);
    status.set_attempts(n / 5);
    status.set_successes(n / 5);
    status.set_acquired(n / 5);
    status.set_skipped_interesting(n / 9);
    status.set_left_uninteresting(3 * n / 2);
    status.set_cache_fill(0.07 * (n / 5));
    status.set_cycle_ms_median(196.0);
    status.set_stage(n == 23 ? proto::EXECUTIVE_STAGE_SEGMENT : proto::EXECUTIVE_STAGE_DRIVE);
    *t->mutable_autonomy() = status;
    t->mutable_sample_cache()->set_volume_m3(40e-6);
    t->mutable_sample_cache()->set_used_m3(40e-6 * status.cache_fill());
    window.link()->Inject(e);
  }
  QApplication::processEvents();  // the layout settles; grab() paints what it shows
  EXPECT_EQ(window.executive_panel()->step_text(), "step 23 of 60");
  EXPECT_EQ(window.executive_panel()->step_log()->rowCount(), 23);
  std::filesystem::create_directories(ROVER_SCREENSHOT_DIR);
  const QString path = QString(ROVER_SCREENSHOT_DIR) + "/executive_panel_fed.png";
  EXPECT_TRUE(window.grab().save(path)) << path.toStdString();
}

// The screenshot of docs/images/ground_station_executive.png, against the rover: the console
// connected to a loopback server on thesis 4.6's sample field, Start pressed on a roam with the
// acquire module, the panel grabbed mid-run once a few steps are logged; then Stop ends it with
// the operator's cause, shown from the telemetry and the final ack.
TEST(ExecutivePanelTest, RunsTheCycleOnTheRoverAndStopEndsIt) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_sim()->set_world_file(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/sample_field.textproto");
  testing::LoopbackServer server(config);
  gui::MainWindow window("127.0.0.1", server.port());
  window.resize(1500, 1000);
  ASSERT_TRUE(window.ShowViewTab("Executive"));
  window.show();
  ExecutivePanel* panel = window.executive_panel();
  ASSERT_TRUE(ProcessUntil([&] { return window.connection_bar()->StateText() == "connected"; }, 10.0));
  Child<QRadioButton>(*panel, "executiveRoam")->click();
  SelectData(Child<QComboBox>(*panel, "executiveModule"), proto::SAMPLE_MODULE_ACQUIRE);
  Child<QSpinBox>(*panel, "executiveMaxSteps")->setValue(40);
  const quint32 start = panel->Start();
  ASSERT_NE(start, 0u);
  // Mid-run: once the sample module has been tried (the field's stones), or 25 steps without one.
  ASSERT_TRUE(ProcessUntil([&] {
    return panel->state_text().startsWith("running") && panel->step_log()->rowCount() >= 4 &&
           (panel->counts_text().indexOf("attempts 0,") == -1 || panel->step_value() >= 25);
  }, 150.0)) << panel->state_text().toStdString() << " / " << panel->end_text().toStdString();
  EXPECT_EQ(panel->step_maximum(), 40);
  EXPECT_FALSE(panel->start_enabled());
  // The status counts the steps done; the newest record is the last of them (numbered from 0).
  const int newest = panel->step_log()->TextAt(0, ExecutiveStepLog::kStep).toInt();
  EXPECT_TRUE(newest == panel->step_value() - 1 || newest == panel->step_value()) << newest << " vs " << panel->step_value();
  EXPECT_FALSE(panel->step_log()->TextAt(0, ExecutiveStepLog::kSeen).isEmpty());
  std::filesystem::create_directories(ROVER_SCREENSHOT_DIR);
  const QString path = QString(ROVER_SCREENSHOT_DIR) + "/ground_station_executive.png";
  EXPECT_TRUE(window.grab().save(path)) << path.toStdString();

  ASSERT_NE(panel->Stop(), 0u);
  ASSERT_TRUE(ProcessUntil([&] { return panel->end_text().startsWith("ended: stopped by the operator"); }, 120.0))
      << panel->end_text().toStdString();
  EXPECT_TRUE(ProcessUntil([&] { return panel->start_enabled(); }, 10.0));
  EXPECT_NE(window.routines()->StateOf(start), "EXECUTING");
}

}  // namespace
}  // namespace rover

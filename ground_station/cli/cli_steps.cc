#include "ground_station/cli/cli_steps.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <utility>
#include <sstream>

namespace rover {
namespace {

std::string Join(const std::vector<std::string>& words) {
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : " ") + w;
  return out;
}

StatusOr<double> ParseNumber(const std::string& word, const char* what) {
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(word.c_str(), &end);
  if (word.empty() || end != word.c_str() + word.size() || errno == ERANGE || !std::isfinite(value)) {
    return Status::Error(std::string("expected a number for ") + what + ", got '" + word + "'");
  }
  return value;
}

// "X,Y,Z" (or "X,Y" when n is 2) in metres.
StatusOr<std::vector<double>> ParsePoint(const std::string& word, std::size_t n, const char* what) {
  std::vector<double> values;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = word.find(',', start);
    StatusOr<double> v = ParseNumber(word.substr(start, comma == std::string::npos ? std::string::npos : comma - start), what);
    if (!v.ok()) return v.status();
    values.push_back(*v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (values.size() != n) {
    return Status::Error(std::string("expected ") + (n == 3 ? "X,Y,Z" : "X,Y") + " for " + what + ", got '" + word + "'");
  }
  return values;
}

// A sample id, or a rover-frame point X,Y,Z.
Status ParseArmTarget(const std::string& word, proto::ArmTarget* target) {
  if (word.find(',') != std::string::npos) {
    StatusOr<std::vector<double>> p = ParsePoint(word, 3, "the target point");
    if (!p.ok()) return p.status();
    target->mutable_point_rover_m()->set_x_m((*p)[0]);
    target->mutable_point_rover_m()->set_y_m((*p)[1]);
    target->mutable_point_rover_m()->set_z_m((*p)[2]);
    return Status::Ok();
  }
  char* end = nullptr;
  errno = 0;
  const unsigned long id = std::strtoul(word.c_str(), &end, 10);
  if (word.empty() || end != word.c_str() + word.size() || errno == ERANGE || id == 0 || id > 0xffffffffUL ||
      word[0] == '-') {
    return Status::Error("expected a sample id (1, 2, ...) or a rover-frame point X,Y,Z in metres, got '" + word + "'");
  }
  target->set_sample_id(static_cast<std::uint32_t>(id));
  return Status::Ok();
}

}  // namespace

std::string CliFaultName(proto::FaultKind kind) {
  switch (kind) {
    case proto::FAULT_STUCK_WHEEL: return "stuck-wheel";
    case proto::FAULT_CAMERA_DROPOUT: return "camera-dropout";
    case proto::FAULT_CAMERA_NOISE: return "camera-noise";
    case proto::FAULT_ARM_ENCODER: return "arm-encoder";
    case proto::FAULT_SOFT_SOIL: return "soft-soil";
    default: return "unknown";
  }
}

std::string CliStepHelp() {
  return "Commands:\n"
         "  status                 print the rover's state and exit\n"
         "  drive forward M        drive M metres forward (negative: backward), in 0.2 m steps\n"
         "  drive backward M       drive M metres backward\n"
         "  rotate DEG             turn in place, counter-clockwise positive, in 10 deg steps\n"
         "  stop                   stop the rover and cancel every queued command (any client)\n"
         "  look                   take a stereo pair and build its terrain map (published to consoles)\n"
         "  segment                look, then find samples in the arm's workspace: each blob's 3-D location,\n"
         "                         size and interest; located samples get ids for the routines\n"
         "  take-authority         take command authority from whoever holds it\n"
         "  release-authority      give command authority up\n"
         "  home-arm               home MicroArm-I on its IR sensors and stow it\n"
         "  designate X,Y,Z [SIZE] add a sample at a rover-frame point (m), optional diameter; prints its id\n"
         "  acquire ID|X,Y,Z       scoop the sample, lift it and deposit it in the cache\n"
         "  image ID|X,Y,Z         micro-camera close-up of the sample (--image-out FILE saves it)\n"
         "  abrade ID|X,Y,Z        hold the rotary abrader on the rock in its force band\n"
         "  deploy ID|X,Y,Z        drive over the sample and lower the instrument tray onto it\n"
         "  trench X,Y LENGTH DEPTH  dig a trench from rover-frame X,Y towards the arm (metres)\n"
         "  goto X Y [--tolerance M] [--planner thesis|improved] [--max-steps N]\n"
         "                         drive to the yard point (X, Y) m: look, plan round the obstacles, step,\n"
         "                         until the estimate is within M (default 0.3 m); progress lines as it goes\n"
         "  roam --steps N         roam with reactive obstacle avoidance for N steps (1..2000)\n"
         "  autonomy start [--goal X,Y] [--acquire off|acquire|image|abrade|deploy] [--steps N]\n"
         "                 [--interest-threshold T] [--beta B] [--time S]\n"
         "                         run fig. 3.31's cycle: look, localize, segment and rate samples, run the\n"
         "                         sample module on an interesting one, one drive step; roams without a goal;\n"
         "                         ends at N steps (default 172), S seconds, the cache full, the goal, a fault\n"
         "  autonomy stop          end the autonomous run after the stage in progress\n"
         "  autonomy status        the executive's stage, counts and recent steps (--json: all of it)\n"
         "  obstacle add X Y RADIUS  designate an obstacle (yard frame, m) the planner goes round\n"
         "  obstacle clear         forget the designated obstacles\n"
         "  obstacle list          print the designated obstacles\n"
         "  sim fault KIND [--clear]  inject (or clear) a fault in the simulator: stuck-wheel, camera-dropout,\n"
         "                         camera-noise, arm-encoder, soft-soil (refused by a rover that is not simulated)\n"
         "  watch                  print telemetry, events and acks until Ctrl-C (or --count)\n"
         "  script FILE            run FILE: one command a line, '#' comments, stop at first failure\n";
}

StatusOr<CliStep> ParseCliStep(const std::vector<std::string>& words) {
  if (words.empty()) return Status::Error("no command given");
  CliStep step;
  step.text = Join(words);
  const std::string& verb = words[0];
  auto want = [&](std::size_t n, const char* usage) -> Status {
    if (words.size() != n) return Status::Error("usage: " + std::string(usage));
    return Status::Ok();
  };
  if (verb == "status") {
    if (auto s = want(1, "status"); !s.ok()) return s;
    step.kind = CliStep::Kind::kStatus;
    return step;
  }
  if (verb == "watch") {
    if (auto s = want(1, "watch"); !s.ok()) return s;
    step.kind = CliStep::Kind::kWatch;
    return step;
  }
  step.kind = CliStep::Kind::kCommand;
  if (verb == "drive") {
    if (auto s = want(3, "drive forward|backward METRES"); !s.ok()) return s;
    if (words[1] != "forward" && words[1] != "backward") {
      return Status::Error("usage: drive forward|backward METRES (got '" + words[1] + "')");
    }
    StatusOr<double> metres = ParseNumber(words[2], "METRES");
    if (!metres.ok()) return metres.status();
    step.command.mutable_drive_forward()->set_distance_m(words[1] == "forward" ? *metres : -*metres);
    return step;
  }
  if (verb == "rotate") {
    if (auto s = want(2, "rotate DEGREES"); !s.ok()) return s;
    StatusOr<double> degrees = ParseNumber(words[1], "DEGREES");
    if (!degrees.ok()) return degrees.status();
    step.command.mutable_rotate()->set_angle_deg(*degrees);
    return step;
  }
  if (verb == "stop") {
    if (auto s = want(1, "stop"); !s.ok()) return s;
    step.command.mutable_stop();
    return step;
  }
  if (verb == "look") {
    if (auto s = want(1, "look"); !s.ok()) return s;
    step.command.mutable_look();
    return step;
  }
  if (verb == "segment") {
    if (auto s = want(1, "segment"); !s.ok()) return s;
    // The stages' images are for the console's overlays; a script wants the blobs.
    step.command.mutable_segment()->set_skip_stage_images(true);
    return step;
  }
  if (verb == "take-authority") {
    if (auto s = want(1, "take-authority"); !s.ok()) return s;
    step.command.mutable_take_authority()->set_force(true);
    return step;
  }
  if (verb == "home-arm") {
    if (auto s = want(1, "home-arm"); !s.ok()) return s;
    step.command.mutable_home_arm();
    return step;
  }
  if (verb == "designate") {
    if (words.size() != 2 && words.size() != 3) return Status::Error("usage: designate X,Y,Z [SIZE_M]");
    StatusOr<std::vector<double>> p = ParsePoint(words[1], 3, "the sample's point");
    if (!p.ok()) return p.status();
    auto* d = step.command.mutable_designate_sample();
    d->mutable_point_rover_m()->set_x_m((*p)[0]);
    d->mutable_point_rover_m()->set_y_m((*p)[1]);
    d->mutable_point_rover_m()->set_z_m((*p)[2]);
    if (words.size() == 3) {
      StatusOr<double> size = ParseNumber(words[2], "SIZE_M");
      if (!size.ok()) return size.status();
      d->set_size_m(*size);
    }
    return step;
  }
  if (verb == "acquire" || verb == "image" || verb == "abrade" || verb == "deploy") {
    if (auto s = want(2, (verb + " SAMPLE_ID|X,Y,Z").c_str()); !s.ok()) return s;
    proto::ArmTarget* target = verb == "acquire"  ? step.command.mutable_acquire_sample()->mutable_target()
                               : verb == "image"  ? step.command.mutable_image_sample()->mutable_target()
                               : verb == "abrade" ? step.command.mutable_abrade_sample()->mutable_target()
                                                  : step.command.mutable_deploy_instrument()->mutable_target();
    if (Status s = ParseArmTarget(words[1], target); !s.ok()) return s;
    return step;
  }
  if (verb == "trench") {
    if (auto s = want(4, "trench X,Y LENGTH_M DEPTH_M"); !s.ok()) return s;
    StatusOr<std::vector<double>> p = ParsePoint(words[1], 2, "the trench's start");
    if (!p.ok()) return p.status();
    StatusOr<double> length = ParseNumber(words[2], "LENGTH_M");
    if (!length.ok()) return length.status();
    StatusOr<double> depth = ParseNumber(words[3], "DEPTH_M");
    if (!depth.ok()) return depth.status();
    auto* t = step.command.mutable_dig_trench();
    t->set_x_m((*p)[0]);
    t->set_y_m((*p)[1]);
    t->set_length_m(*length);
    t->set_depth_m(*depth);
    return step;
  }
  if (verb == "goto") {
    const char* usage = "goto X Y [--tolerance M] [--planner thesis|improved] [--max-steps N]";
    if (words.size() < 3 || words.size() % 2 == 0) return Status::Error(std::string("usage: ") + usage);
    StatusOr<double> x = ParseNumber(words[1], "X");
    if (!x.ok()) return x.status();
    StatusOr<double> y = ParseNumber(words[2], "Y");
    if (!y.ok()) return y.status();
    proto::GoTo* g = step.command.mutable_goto_();
    g->set_x_m(*x);
    g->set_y_m(*y);
    for (std::size_t i = 3; i + 1 < words.size(); i += 2) {
      const std::string& flag = words[i];
      const std::string& value = words[i + 1];
      if (flag == "--tolerance") {
        StatusOr<double> m = ParseNumber(value, "--tolerance");
        if (!m.ok()) return m.status();
        if (*m <= 0.0) return Status::Error("--tolerance must be positive, got '" + value + "'");
        g->set_tolerance_m(*m);
      } else if (flag == "--planner") {
        if (value != "thesis" && value != "improved") {
          return Status::Error("--planner takes thesis or improved, got '" + value + "'");
        }
        g->set_planner(value == "thesis" ? proto::PLANNER_THESIS : proto::PLANNER_IMPROVED);
      } else if (flag == "--max-steps") {
        StatusOr<double> n = ParseNumber(value, "--max-steps");
        if (!n.ok()) return n.status();
        if (*n < 1 || *n > 2000 || *n != std::floor(*n)) {
          return Status::Error("--max-steps takes a whole number 1..2000, got '" + value + "'");
        }
        g->set_max_steps(static_cast<std::uint32_t>(*n));
      } else {
        return Status::Error(std::string("usage: ") + usage + " (got '" + flag + "')");
      }
    }
    return step;
  }
  if (verb == "roam") {
    if (words.size() != 3 || words[1] != "--steps") return Status::Error("usage: roam --steps N");
    StatusOr<double> n = ParseNumber(words[2], "N");
    if (!n.ok()) return n.status();
    if (*n < 1 || *n > 2000 || *n != std::floor(*n)) {
      return Status::Error("roam --steps takes a whole number 1..2000, got '" + words[2] + "'");
    }
    step.command.mutable_roam()->set_steps(static_cast<std::uint32_t>(*n));
    return step;
  }
  if (verb == "autonomy") {
    const char* usage =
        "autonomy start [--goal X,Y] [--acquire off|acquire|image|abrade|deploy] [--steps N] "
        "[--interest-threshold T] [--beta B] [--time S] | autonomy stop | autonomy status";
    if (words.size() == 2 && words[1] == "stop") {
      step.command.mutable_autonomy_stop();
      return step;
    }
    if (words.size() == 2 && words[1] == "status") {
      step.command.mutable_autonomy_status();
      return step;
    }
    if (words.size() < 2 || words[1] != "start" || words.size() % 2 != 0) {
      return Status::Error(std::string("usage: ") + usage);
    }
    proto::AutonomyStart* a = step.command.mutable_autonomy_start();
    for (std::size_t i = 2; i + 1 < words.size(); i += 2) {
      const std::string& flag = words[i];
      const std::string& value = words[i + 1];
      if (flag == "--goal") {
        StatusOr<std::vector<double>> p = ParsePoint(value, 2, "--goal");
        if (!p.ok()) return p.status();
        a->mutable_goal()->set_x_m((*p)[0]);
        a->mutable_goal()->set_y_m((*p)[1]);
      } else if (flag == "--acquire") {
        const std::vector<std::pair<std::string, proto::SampleModule>> modules = {
            {"off", proto::SAMPLE_MODULE_OFF},         {"acquire", proto::SAMPLE_MODULE_ACQUIRE},
            {"image", proto::SAMPLE_MODULE_IMAGE},     {"abrade", proto::SAMPLE_MODULE_ABRADE},
            {"deploy", proto::SAMPLE_MODULE_DEPLOY}};
        bool found = false;
        for (const auto& [name, module] : modules) {
          if (name != value) continue;
          a->set_module(module);
          found = true;
        }
        if (!found) return Status::Error("--acquire takes off, acquire, image, abrade or deploy, got '" + value + "'");
      } else if (flag == "--steps") {
        StatusOr<double> n = ParseNumber(value, "--steps");
        if (!n.ok()) return n.status();
        if (*n < 1 || *n > 2000 || *n != std::floor(*n)) {
          return Status::Error("--steps takes a whole number 1..2000, got '" + value + "'");
        }
        a->set_max_steps(static_cast<std::uint32_t>(*n));
      } else if (flag == "--interest-threshold" || flag == "--beta" || flag == "--time") {
        StatusOr<double> v = ParseNumber(value, flag.c_str());
        if (!v.ok()) return v.status();
        if (!(*v > 0.0)) return Status::Error(flag + " must be a positive number, got '" + value + "'");
        if (flag == "--interest-threshold") a->set_interest_threshold(*v);
        if (flag == "--beta") a->set_beta(*v);
        if (flag == "--time") a->set_max_duration_s(*v);
      } else {
        return Status::Error(std::string("usage: ") + usage + " (got '" + flag + "')");
      }
    }
    return step;
  }
  if (verb == "obstacle") {
    const char* usage = "obstacle add X Y RADIUS | obstacle clear | obstacle list";
    if (words.size() < 2) return Status::Error(std::string("usage: ") + usage);
    if (words[1] == "add") {
      if (words.size() != 5) return Status::Error("usage: obstacle add X Y RADIUS");
      StatusOr<double> x = ParseNumber(words[2], "X");
      if (!x.ok()) return x.status();
      StatusOr<double> y = ParseNumber(words[3], "Y");
      if (!y.ok()) return y.status();
      StatusOr<double> r = ParseNumber(words[4], "RADIUS");
      if (!r.ok()) return r.status();
      if (*r <= 0.0) return Status::Error("RADIUS must be positive, got '" + words[4] + "'");
      auto* add = step.command.mutable_obstacle()->mutable_add();
      add->set_x_m(*x);
      add->set_y_m(*y);
      add->set_radius_m(*r);
      return step;
    }
    if (words[1] == "clear" && words.size() == 2) {
      step.command.mutable_obstacle()->mutable_clear();
      return step;
    }
    if (words[1] == "list" && words.size() == 2) {
      step.command.mutable_obstacle()->mutable_list();
      return step;
    }
    return Status::Error(std::string("usage: ") + usage + " (got '" + Join(words) + "')");
  }
  if (verb == "sim") {
    const char* usage = "sim fault stuck-wheel|camera-dropout|camera-noise|arm-encoder|soft-soil [--clear]";
    const bool clear = words.size() == 4 && words[3] == "--clear";
    if ((words.size() != 3 && !clear) || words[1] != "fault") return Status::Error("usage: " + std::string(usage));
    for (proto::FaultKind kind : {proto::FAULT_STUCK_WHEEL, proto::FAULT_CAMERA_DROPOUT, proto::FAULT_CAMERA_NOISE,
                                  proto::FAULT_ARM_ENCODER, proto::FAULT_SOFT_SOIL}) {
      if (words[2] != CliFaultName(kind)) continue;
      step.command.mutable_sim_fault()->set_kind(kind);
      step.command.mutable_sim_fault()->set_clear(clear);
      return step;
    }
    return Status::Error("unknown fault '" + words[2] + "'; usage: " + usage);
  }
  if (verb == "release-authority") {
    if (auto s = want(1, "release-authority"); !s.ok()) return s;
    step.command.mutable_release_authority();
    return step;
  }
  return Status::Error("unknown command '" + verb + "' (try --help)");
}

StatusOr<std::vector<CliStep>> ParseCliScript(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open the script");
  std::vector<CliStep> steps;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream tokens(line);
    std::vector<std::string> words;
    for (std::string w; tokens >> w;) words.push_back(w);
    if (words.empty()) continue;
    const std::string where = path + ":" + std::to_string(number) + ": ";
    if (words[0] == "watch" || words[0] == "script") {
      return Status::Error(where + "'" + words[0] + "' cannot run inside a script");
    }
    StatusOr<CliStep> step = ParseCliStep(words);
    if (!step.ok()) return Status::Error(where + step.status().message());
    steps.push_back(std::move(step).value());
  }
  if (steps.empty()) return Status::Error(path + ": the script has no commands");
  return steps;
}

}  // namespace rover

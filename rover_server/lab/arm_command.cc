#include "rover_server/lab/arm_command.h"

#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/geometry/pose2.h"
#include "common/kinematics/micro_arm_ik.h"
#include "common/options/options_loader.h"
#include "proto/options.pb.h"
#include "rover_server/lab/arm_eval.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/manipulation/manipulation_options.h"

namespace rover {
namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

// "a,b,c" into numbers; false on anything else.
bool ParseList(const std::string& text, std::size_t n, std::vector<double>* out) {
  out->clear();
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    try {
      std::size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) return false;
      out->push_back(v);
    } catch (const std::exception&) {
      return false;
    }
  }
  return out->size() == n;
}

std::string JsonArray(const double* v, int n) {
  std::string out = "[";
  char buf[40];
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof(buf), "%s%.17g", i ? ", " : "", v[i]);
    out += buf;
  }
  return out + "]";
}

StatusOr<proto::ManipulationOptions> LoadManipulation(const std::string& config_dir, const std::vector<std::string>& files) {
  proto::RoverConfig config;
  if (Status s = LoadLayeredOptions(config_dir, files, &config); !s.ok()) return s;
  proto::ManipulationOptions o = ResolveManipulationOptions(config.manipulation());
  if (Status s = ValidateManipulationOptions(o); !s.ok()) return s;
  return o;
}

struct KinematicsArgs {
  double x = 0, y = 0, z = 0;
  std::string tool = "scoop", pointing, joints, frame = "arm", config_dir, theta5;
  std::vector<std::string> config_files;
  bool json = false, degrees = false;
};

int RunIk(const KinematicsArgs& a) {
  ArmTool tool;
  if (!ParseArmTool(a.tool, &tool)) {
    std::cerr << "rover_lab ik: --tool must be scoop, abrader or camera (got '" << a.tool << "')\n";
    return kExitUsage;
  }
  StatusOr<proto::ManipulationOptions> o = LoadManipulation(a.config_dir, a.config_files);
  if (!o.ok()) {
    std::cerr << "rover_lab ik: " << o.status().message() << "\n";
    return kExitUsage;
  }
  IkRequest r;
  r.tool = tool;
  r.position_m = {a.x, a.y, a.z};
  if (!a.pointing.empty()) {
    std::vector<double> n;
    if (!ParseList(a.pointing, 3, &n)) {
      std::cerr << "rover_lab ik: --pointing wants nx,ny,nz\n";
      return kExitUsage;
    }
    r.pointing = {n[0], n[1], n[2]};
  }
  if (!a.theta5.empty()) {
    std::vector<double> t5;
    if (!ParseList(a.theta5, 1, &t5)) {
      std::cerr << "rover_lab ik: --theta5 wants one angle\n";
      return kExitUsage;
    }
    r.theta5_rad = a.degrees ? DegToRad(t5[0]) : t5[0];
  }
  if (a.frame == "rover") {
    const Eigen::Isometry3d T_arm0_rover = ToIsometry(o->hand_eye().t_rover_arm0()).inverse();
    r.position_m = T_arm0_rover * r.position_m;
    r.pointing = T_arm0_rover.linear() * r.pointing;
  }
  const MicroArmIk ik(MicroArmKinematics(), IkLimitsFrom(*o), DegToRad(o->pointing_tolerance_deg()));
  const IkResult result = ik.Solve(r);
  if (!result.ok()) {
    const std::string why = ik.Explain(r, result.failure);
    if (a.json) {
      std::string escaped;
      for (char c : why) escaped += c == '"' ? std::string("\\\"") : std::string(1, c);
      std::cout << "{\"error\": \"" << IkFailureName(result.failure) << "\", \"reason\": \"" << escaped << "\"}\n";
    }
    std::cerr << "rover_lab ik: " << why << "\n";
    return kExitFailed;
  }
  if (a.json) {
    std::cout << "{\"joints_rad\": " << JsonArray(result.q_rad.data(), 5) << "}\n";
  } else {
    std::printf("joints (deg): %.4f %.4f %.4f %.4f %.4f\n", RadToDeg(result.q_rad[0]), RadToDeg(result.q_rad[1]),
                RadToDeg(result.q_rad[2]), RadToDeg(result.q_rad[3]), RadToDeg(result.q_rad[4]));
    std::printf("joints (rad): %.9f %.9f %.9f %.9f %.9f\n", result.q_rad[0], result.q_rad[1], result.q_rad[2], result.q_rad[3],
                result.q_rad[4]);
  }
  return 0;
}

int RunFk(const KinematicsArgs& a) {
  ArmTool tool;
  if (!ParseArmTool(a.tool, &tool)) {
    std::cerr << "rover_lab fk: --tool must be scoop, abrader or camera (got '" << a.tool << "')\n";
    return kExitUsage;
  }
  std::vector<double> q;
  if (!ParseList(a.joints, 5, &q)) {
    std::cerr << "rover_lab fk: --joints wants five angles a,b,c,d,e\n";
    return kExitUsage;
  }
  MicroArmJoints joints;
  for (int i = 0; i < 5; ++i) joints[i] = a.degrees ? DegToRad(q[i]) : q[i];
  ToolPose pose = MicroArmKinematics().Tool(tool, joints);
  if (a.frame == "rover") {
    StatusOr<proto::ManipulationOptions> o = LoadManipulation(a.config_dir, a.config_files);
    if (!o.ok()) {
      std::cerr << "rover_lab fk: " << o.status().message() << "\n";
      return kExitUsage;
    }
    const Eigen::Isometry3d T = ToIsometry(o->hand_eye().t_rover_arm0());
    pose = {T * pose.position_m, T.linear() * pose.pointing};
  }
  if (a.json) {
    std::cout << "{\"position_m\": " << JsonArray(pose.position_m.data(), 3) << ", \"pointing\": " << JsonArray(pose.pointing.data(), 3)
              << "}\n";
  } else {
    std::printf("%s at (%.6f, %.6f, %.6f) m, pointing (%.6f, %.6f, %.6f), %s frame\n", ArmToolName(tool), pose.position_m.x(),
                pose.position_m.y(), pose.position_m.z(), pose.pointing.x(), pose.pointing.y(), pose.pointing.z(),
                a.frame.c_str());
  }
  return 0;
}

}  // namespace

void AddArmCommands(CLI::App& app) {
  auto args = std::make_shared<KinematicsArgs>();
  args->config_dir = DefaultDeployDir() + "/config";
  auto common = [args](CLI::App* c) {
    c->add_option("--tool", args->tool, "scoop (gripper-scoop), abrader or camera")->capture_default_str();
    c->add_option("--frame", args->frame, "arm: appendix A's frame 0; rover: through the hand-eye transform")
        ->check(CLI::IsMember({"arm", "rover"}))
        ->capture_default_str();
    c->add_flag("--deg", args->degrees, "angles in degrees instead of radians");
    c->add_flag("--json", args->json, "print JSON");
    c->add_option("--config-dir", args->config_dir, "RoverConfig directory (joint limits, hand-eye)")->capture_default_str();
    c->add_option("--config", args->config_files, "more RoverConfig files, merged in order");
  };
  CLI::App* ik = app.add_subcommand("ik", "MicroArm-I inverse kinematics (appendix A.2): joint angles for a tool pose");
  ik->add_option("--x", args->x, "tool point x, m")->required();
  ik->add_option("--y", args->y, "tool point y, m")->required();
  ik->add_option("--z", args->z, "tool point z, m")->required();
  ik->add_option("--pointing", args->pointing, "the tool's working direction nx,ny,nz (default 0,0,-1: down)");
  ik->add_option("--theta5", args->theta5, "jaw opening (the scoop's tip moves with it); default 0");
  common(ik);
  ik->callback([args] {
    const int rc = RunIk(*args);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
  CLI::App* fk = app.add_subcommand("fk", "MicroArm-I forward kinematics (appendix A.1): a tool's pose for joint angles");
  fk->add_option("--joints", args->joints, "theta1..theta5 as a,b,c,d,e (radians, or degrees with --deg)")->required();
  common(fk);
  fk->callback([args] {
    const int rc = RunFk(*args);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });

  // `eval` may be shared with other evaluations: add `arm` to it.
  CLI::App* eval = nullptr;
  try {
    eval = app.get_subcommand("eval");
  } catch (const CLI::OptionNotFound&) {
    eval = app.add_subcommand("eval", "evaluations in the simulated yard");
    eval->require_subcommand(1);
  }
  struct EvalArgs {
    int trials = 200;
    std::uint64_t seed = 1;
    bool json = false, quiet = false;
    std::vector<std::string> routines;
    std::string config_dir, shard;
    std::vector<std::string> config_files;
  };
  auto e = std::make_shared<EvalArgs>();
  e->config_dir = DefaultDeployDir() + "/config";
  CLI::App* arm = eval->add_subcommand(
      "arm", "MicroArm-I routines on random reachable samples and soils: success rate, mean duration, trench volume per minute "
             "against the fixed pattern");
  arm->add_option("--trials", e->trials, "trials per routine")->check(CLI::Range(1, 100000))->capture_default_str();
  arm->add_option("--seed", e->seed, "seed of the trials, the calibration and the mounting error")->capture_default_str();
  arm->add_option("--routines", e->routines, "a subset of acquire, image, abrade, deploy, trench")
      ->delimiter(',')
      ->check(CLI::IsMember({"acquire", "image", "abrade", "deploy", "trench"}));
  arm->add_option("--shard", e->shard, "run only trials t with t % N == K - 1 (K/N, 1 <= K <= N)");
  arm->add_flag("--json", e->json, "print JSON");
  arm->add_flag("--quiet", e->quiet, "no progress lines on stderr");
  arm->add_option("--config-dir", e->config_dir, "RoverConfig directory (the manipulation options)")->capture_default_str();
  arm->add_option("--config", e->config_files, "more RoverConfig files, merged in order");
  arm->callback([e] {
    StatusOr<proto::ManipulationOptions> o = LoadManipulation(e->config_dir, e->config_files);
    if (!o.ok()) {
      std::cerr << "rover_lab eval arm: " << o.status().message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
    StatusOr<Shard> shard = ParseShard(e->shard);
    if (!shard.ok()) {
      std::cerr << "rover_lab eval arm: " << shard.status().message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
    ArmEvalOptions options;
    options.trials = e->trials;
    options.seed = e->seed;
    options.shard_index = shard->index;
    options.shard_count = shard->count;
    if (!e->routines.empty()) options.routines = e->routines;
    options.manipulation = *o;
    if (!e->quiet) options.log = [](const std::string& line) { std::cerr << line << std::endl; };
    StatusOr<ArmEvalReport> report = RunArmEval(options);
    if (!report.ok()) {
      std::cerr << "rover_lab eval arm: " << report.status().message() << "\n";
      throw CLI::RuntimeError(kExitFailed);
    }
    std::cout << (e->json ? ArmEvalJson(*report) : ArmEvalText(*report));
  });
}

}  // namespace rover

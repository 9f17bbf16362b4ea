// rover_lab: runs the rover's algorithms offline on files, for researchers with their own data
// and for evaluation. Each tool is a subcommand.
#include <iostream>

#include <CLI/CLI.hpp>
#include <google/protobuf/util/json_util.h>

#include "common/options/options_loader.h"
#include "proto/options.pb.h"
#include "rover_server/lab/arm_command.h"
#include "rover_server/lab/eval_navigation_command.h"
#include "rover_server/lab/eval_roaming_acquisition_command.h"
#include "rover_server/lab/eval_segmentation_command.h"
#include "rover_server/lab/eval_stereo_command.h"
#include "rover_server/lab/calibrate_command.h"
#include "rover_server/lab/estimation_commands.h"
#include "rover_server/lab/load_command.h"
#include "rover_server/lab/sky_command.h"
#include "rover_server/lab/stereo_command.h"
#include "rover_server/lab/sim_calibration_command.h"
#include "rover_server/lab/sim_render_command.h"

int main(int argc, char** argv) {
  CLI::App app{"rover_lab: the rover's algorithms, offline, on files"};
  app.require_subcommand(1);

  auto* check = app.add_subcommand(
      "check-config", "load RoverConfig text files the way rover_server does and print the result");
  std::string config_dir = rover::DefaultDeployDir() + "/config";
  std::vector<std::string> files;
  bool json = false;
  check->add_option("--config-dir", config_dir, "directory whose *.textproto files load first")
      ->capture_default_str();
  check->add_option("--config", files, "more files, merged in order");
  check->add_flag("--json", json, "print the merged configuration as JSON");
  rover::AddSimRenderCommand(app);
  rover::AddSimCalibrationCommands(*app.get_subcommand("sim"));

  rover::AddStereoCommand(app);
  CLI::App* eval = app.add_subcommand("eval", "evaluations of the algorithms in the simulated yard");
  eval->require_subcommand(1);
  rover::AddEvalStereoCommand(*eval);
  rover::AddEvalLocalizationCommand(*eval);
  rover::AddRegisterCommand(app);
  rover::AddEvalSegmentationCommand(*eval);
  rover::AddEvalNavigationCommands(*eval);
  rover::AddEvalRoamingAcquisitionCommand(*eval);
  rover::AddArmCommands(app);  // ik, fk and eval arm
  rover::AddCalibrateCommand(app);
  rover::AddSkyCommand(app);
  rover::AddLoadCommand(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a tool's own result, already reported
  } catch (const CLI::ParseError& e) {
    // --help exits 0; any usage error exits 2 (CLI11's own codes are not ours).
    return app.exit(e) == 0 ? 0 : 2;
  }

  if (check->parsed()) {
    rover::proto::RoverConfig config;
    if (auto s = rover::LoadLayeredOptions(config_dir, files, &config); !s.ok()) {
      std::cerr << "rover_lab check-config: " << s.message() << "\n";
      return 2;
    }
    if (json) {
      std::string out;
      google::protobuf::util::JsonPrintOptions options;
      options.add_whitespace = true;
      options.preserve_proto_field_names = true;
      (void)google::protobuf::util::MessageToJsonString(config, &out, options);
      std::cout << out;
    } else {
      std::cout << config.DebugString();
    }
    return 0;
  }
  return 0;
}

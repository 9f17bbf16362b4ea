// The options loader on arbitrary text: the input is one more --config file, merged over the
// documented defaults and deploy/config as rover_server merges it, then validated by the checks
// rover_server runs at start-up on the server, drive, simulator and estimator options (the
// camera, perception and arm options have their own loaders' checks, outside this harness).
// A file that parses must either validate or be refused with a sentence; a file that does not
// parse must be refused with a sentence that names the file and leave the configuration as it
// was. Checks, besides "no crash, leak or UB", exactly that.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/options/options_loader.h"
#include "proto/options.pb.h"
#include "rover_server/behaviors/drive_options.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/server/server_options.h"
#include "rover_server/sim/sim_arm_options.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/sim_options.h"
#include "tests/fuzz/fuzz_input_file.h"

namespace {

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "options_fuzzer: %s\n", what.c_str());
  std::abort();
}

const rover::proto::RoverConfig& BaseConfig() {
  static const rover::proto::RoverConfig* config = [] {
    auto* c = new rover::proto::RoverConfig();
    *c->mutable_sim_drive() = rover::DefaultSimDriveOptions();
    *c->mutable_sim_arm() = rover::DefaultSimArmOptions();
    *c->mutable_estimation() = rover::DefaultEstimationOptions();
    const rover::Status loaded = rover::LoadLayeredOptions(rover::DefaultDeployDir() + "/config", {}, c);
    if (!loaded.ok()) Fail("cannot load the deploy configuration: " + loaded.message());
    return c;
  }();
  return *config;
}

void CheckRefusal(const rover::Status& status) {
  if (!status.ok() && status.message().empty()) Fail("a refusal without a sentence");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const rover::proto::RoverConfig& base = BaseConfig();
  const std::string path = rover::fuzz::WriteInputFile(data, size, ".textproto");
  rover::proto::RoverConfig config = base;
  const rover::Status merged = rover::MergeTextProtoFile(path, &config);
  if (!merged.ok()) {
    if (merged.message().find(path) == std::string::npos) Fail("a parse error that does not name the file");
    if (config.SerializeAsString() != base.SerializeAsString()) Fail("a refused file changed the configuration");
    return 0;
  }
  CheckRefusal(rover::ValidateServerOptions(config.server()));
  CheckRefusal(rover::ValidateDriveOptions(config.drive()));
  CheckRefusal(rover::ValidateSimOptions(config.sim()));
  CheckRefusal(rover::ValidateSimDriveOptions(config.sim_drive()));
  CheckRefusal(rover::ValidateSimArmOptions(config.sim_arm()));
  CheckRefusal(rover::ValidateEstimationOptions(config.estimation()));
  return 0;
}

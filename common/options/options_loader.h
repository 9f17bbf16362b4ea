#pragma once

#include <string>
#include <vector>

#include "common/status/status.h"

namespace google::protobuf {
class Message;
}

namespace rover {

// The deploy/ folder holding config/ and worlds/: $ROVER_DEPLOY_DIR when set, else the source
// tree's deploy/ folder this binary was built from.
std::string DefaultDeployDir();

// Parses a Protobuf text file and merges it into `message` (fields already set are overridden,
// repeated fields appended). Errors name the file, line and column.
Status MergeTextProtoFile(const std::string& path, google::protobuf::Message* message);

// Merges every *.textproto in `config_dir` in name order, then each of `extra_files` in the order
// given, so a later file overrides an earlier one field by field.
Status LoadLayeredOptions(const std::string& config_dir, const std::vector<std::string>& extra_files,
                          google::protobuf::Message* message);

}  // namespace rover

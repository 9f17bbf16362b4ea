#include "common/options/options_loader.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>

namespace rover {
namespace {

class CollectingErrors : public google::protobuf::io::ErrorCollector {
 public:
  explicit CollectingErrors(std::string path) : path_(std::move(path)) {}
  void AddError(int line, int column, const std::string& message) override {
    if (!first_.empty()) return;
    // The tokenizer counts from zero; editors count from one.
    first_ = path_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " +
             message;
  }
  const std::string& first() const { return first_; }

 private:
  std::string path_;
  std::string first_;
};

// Clears in `base` every repeated field that `layer` sets, recursing into singular messages both
// have, so the layer's list replaces the earlier one instead of extending it.
void ClearRepeatedFieldsSetIn(const google::protobuf::Message& layer, google::protobuf::Message* base) {
  const google::protobuf::Reflection* lr = layer.GetReflection();
  const google::protobuf::Reflection* br = base->GetReflection();
  std::vector<const google::protobuf::FieldDescriptor*> fields;
  lr->ListFields(layer, &fields);
  for (const auto* field : fields) {
    if (field->is_repeated()) {
      br->ClearField(base, field);
    } else if (field->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE && br->HasField(*base, field)) {
      ClearRepeatedFieldsSetIn(lr->GetMessage(layer, field), br->MutableMessage(base, field));
    }
  }
}

}  // namespace

std::string DefaultDeployDir() {
  if (const char* env = std::getenv("ROVER_DEPLOY_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return ROVER_SOURCE_DEPLOY_DIR;
}

Status MergeTextProtoFile(const std::string& path, google::protobuf::Message* message) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open the file");
  std::stringstream text;
  text << in.rdbuf();
  google::protobuf::TextFormat::Parser parser;
  CollectingErrors errors(path);
  parser.RecordErrorsTo(&errors);
  // The text is merged into a copy field by field as written, so a later file can set a field
  // back to zero (Message::MergeFrom of a parsed layer would skip proto3 zeros), and a list it
  // gives replaces the earlier list. The copy keeps the message untouched when the file fails.
  std::unique_ptr<google::protobuf::Message> layer(message->New());
  if (!parser.ParseFromString(text.str(), layer.get())) {
    return Status::Error(errors.first().empty() ? path + ": not a valid " +
                                                      message->GetTypeName() + " text file"
                                                : errors.first());
  }
  std::unique_ptr<google::protobuf::Message> merged(message->New());
  merged->CopyFrom(*message);
  ClearRepeatedFieldsSetIn(*layer, merged.get());
  google::protobuf::TextFormat::Parser second_pass;
  if (!second_pass.MergeFromString(text.str(), merged.get())) {
    return Status::Error(path + ": not a valid " + message->GetTypeName() + " text file");
  }
  message->CopyFrom(*merged);
  return Status::Ok();
}

Status LoadLayeredOptions(const std::string& config_dir, const std::vector<std::string>& extra_files,
                          google::protobuf::Message* message) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  if (!config_dir.empty()) {
    std::error_code ec;
    if (!fs::is_directory(config_dir, ec)) {
      return Status::Error(config_dir + ": not a configuration directory");
    }
    for (const auto& entry : fs::directory_iterator(config_dir, ec)) {
      if (entry.is_regular_file() && entry.path().extension() == ".textproto") {
        files.push_back(entry.path().string());
      }
    }
    std::sort(files.begin(), files.end());
  }
  files.insert(files.end(), extra_files.begin(), extra_files.end());
  for (const auto& file : files) {
    if (Status status = MergeTextProtoFile(file, message); !status.ok()) return status;
  }
  return Status::Ok();
}

}  // namespace rover

#include "rover_server/archive/archive_names.h"

#include "proto/envelope.pb.h"

namespace rover {

std::string EnvelopeKindName(int body_case) {
  const auto* field = proto::Envelope::descriptor()->FindFieldByNumber(body_case);
  return field && field->containing_oneof() ? field->name() : "unknown";
}

int EnvelopeKindFromName(const std::string& name) {
  const auto* field = proto::Envelope::descriptor()->FindFieldByName(name);
  return field && field->containing_oneof() ? field->number() : -1;
}

std::string AckStateShortName(proto::AckState state) {
  const std::string name = proto::AckState_Name(state);
  return name.rfind("ACK_", 0) == 0 ? name.substr(4) : name;
}

bool IsFinalAck(proto::AckState state) {
  return state == proto::ACK_COMPLETED || state == proto::ACK_FAILED || state == proto::ACK_CANCELLED ||
         state == proto::ACK_REJECTED;
}

}  // namespace rover

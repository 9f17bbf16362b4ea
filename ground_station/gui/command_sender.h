#pragma once

#include <functional>

#include <QString>

#include "proto/commands.pb.h"

namespace rover::gui {

// How a panel hands a command to the link: sends it with a description for the routines table and
// returns its sequence, 0 when it could not be sent (the console's RoutinesPanel::Request; a
// recorder in tests).
using CommandSender = std::function<quint32(const proto::Command& command, const QString& description)>;

}  // namespace rover::gui

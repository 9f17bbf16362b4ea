#pragma once

#include <QImage>

#include "proto/imagery.pb.h"

namespace rover::gui {

// A wire image as a QImage (a deep copy); null when the encoding is unknown or the data short.
QImage ToQImage(const proto::Image& image);

}  // namespace rover::gui

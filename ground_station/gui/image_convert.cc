#include "ground_station/gui/image_convert.h"

namespace rover::gui {

QImage ToQImage(const proto::Image& image) {
  switch (image.encoding()) {
    case proto::Image::ENCODING_GRAY8: {
      const std::size_t expected = static_cast<std::size_t>(image.width()) * image.height();
      if (image.width() == 0 || image.data().size() < expected) return {};
      QImage out(reinterpret_cast<const uchar*>(image.data().data()), static_cast<int>(image.width()),
                 static_cast<int>(image.height()), static_cast<int>(image.width()), QImage::Format_Grayscale8);
      return out.copy();
    }
    case proto::Image::ENCODING_PNG: {
      QImage out;
      out.loadFromData(reinterpret_cast<const uchar*>(image.data().data()), static_cast<int>(image.data().size()), "PNG");
      return out;
    }
    default:
      return {};
  }
}

}  // namespace rover::gui

#pragma once

#include <cstdio>
#include <stdexcept>
#include <string>

namespace msact {

/// An image size as every msact flag and file writes it, "HEIGHTxWIDTH" [px] (e.g. "480x640"),
/// into height and width. Header-only, so that builds without the service runtime (the model
/// alone) parse sizes the same way. @throws std::invalid_argument naming the text unless both
/// are positive integers and nothing follows.
inline void ParseImageSize(const std::string& text, int* height_px, int* width_px) {
  int height = 0, width = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%dx%d%c", &height, &width, &extra) != 2 || height <= 0 ||
      width <= 0) {
    throw std::invalid_argument("image size '" + text + "' is not HEIGHTxWIDTH (e.g. 480x640)");
  }
  *height_px = height;
  *width_px = width;
}

}  // namespace msact

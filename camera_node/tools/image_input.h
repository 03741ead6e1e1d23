// Reading an image file for a probability map (camera_map, camera_separation): what the file
// holds is checked and, where it can be, converted, and each conversion is said.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/frame.h"
#include "common/config/rig.pb.h"

namespace asparagus::camera {

struct ImageInput {
  // RGB8 (R, G, B) cropped to even size; or, for a frame of a dataset, the rig camera's pixel
  // format (a BayerRG8 mosaic stays a mosaic).
  Frame frame;
  config::ColourEncoding encoding = config::SRGB;
  // One line per conversion made, and the encoding with where it came from.
  std::vector<std::string> notes;
};

// Reads `path` for a map. The encoding is `encoding` when given; else what the camera delivered:
// for a frame inside a simulator dataset (<dataset>/<camera>/<n>.png beside <dataset>/rig.pbtxt)
// the rig camera's encoding (unset there: LINEAR), for any other image SRGB (photo cameras and
// JPEG files). Conversions: 16-bit images are scaled to 8 bits from the bit depth their largest
// value needs (8, 10, 12, 14 or 16 bits, so 12-bit data is not flattened to 0-15); an alpha channel
// is dropped. Refused, with std::runtime_error naming the image and the reason: unreadable or
// truncated files (a JPEG without its end marker), grayscale images outside a dataset (a
// colour map needs colour), images smaller than 2x2, other depths.
ImageInput ReadImageInput(const std::string& path, std::optional<config::ColourEncoding> encoding);

}  // namespace asparagus::camera

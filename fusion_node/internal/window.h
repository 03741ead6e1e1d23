// Window lines (fusion_node_config.proto: window_length_m): a camera's line through the base of
// another camera's arm, from its spear cells in a window along its ray past that base, for a
// spear whose arm in that camera merged into a nearer object's blob.
#pragma once

#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/fusion_types.h"

namespace asparagus::fusion::internal {

// Camera `tile`'s line through the base of `own` (another camera's arm), from the tile's spear
// cells in a window along the camera's ray past the base (window_length_m); false when they do
// not make one bar along the ray. The base is where own's line meets that line: both are refined
// together, from the point of own's line on the blob nearest its near end.
bool WindowLine(const GroundTile& tile, int camera, const Arm& own, const config::FusionHypotheses& o, Arm* out);

// How far past the base a window line's cells run along its ray: the window (at least its whole
// length), then walked on as an arm's tip is (with that walk off, at the threshold); -1 when they
// run into the tile's border.
double WindowExtent(const GroundTile& tile, const config::FusionHypotheses& o, const Arm& line);

}  // namespace asparagus::fusion::internal

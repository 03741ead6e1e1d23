#include "camera_node/node/tile_msg.h"

#include <cstring>

#include "common/msg_conversions.h"

namespace asparagus::camera {

asparagus_msgs::msg::GroundTile ToMsg(const Tile& tile) {
  asparagus_msgs::msg::GroundTile m;
  m.header().stamp(ToMsgTime(tile.trigger_stamp_ns));
  m.header().frame_id("rig");
  m.camera_id(tile.camera_id);
  m.frame_index(tile.frame_index);
  m.calibration_version(tile.calibration_version);
  m.region().origin_x_m(tile.grid.origin_x_m);
  m.region().origin_y_m(tile.grid.origin_y_m);
  m.region().resolution_m_per_px(tile.grid.resolution_m_per_px);
  m.region().width_px(static_cast<uint32_t>(tile.grid.width_px));
  m.region().height_px(static_cast<uint32_t>(tile.grid.height_px));
  m.camera_position_rig(ToMsgPoint(tile.camera_position_rig));
  const cv::Mat& d = tile.data;
  m.data().resize(d.total());
  for (int r = 0; r < d.rows; ++r) std::memcpy(m.data().data() + r * d.cols, d.ptr(r), d.cols);
  m.seen().resize(tile.footprint.spans.size());
  for (size_t i = 0; i < tile.footprint.spans.size(); ++i) {
    const PixelSpan& s = tile.footprint.spans[i];
    m.seen()[i].v(s.v);
    m.seen()[i].begin(s.begin);
    m.seen()[i].end(s.end);
  }
  return m;
}

}  // namespace asparagus::camera

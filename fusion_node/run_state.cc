#include "fusion_node/run_state.h"

#include <algorithm>

#include "fusion_node/fusion_state.pb.h"

namespace asparagus::fusion {

bool ImageSchedule::Take(TimeNs stamp_ns, bool has_image) {
  if (period_ns_ <= 0 || !has_image || stamp_ns < next_ns_) return false;
  next_ns_ = stamp_ns + period_ns_ - period_ns_ / 4;
  return true;
}

std::string SerializeRunState(const RunState& state, const std::vector<std::string>& camera_ids) {
  proto::FusionState p;
  for (const std::string& id : camera_ids) p.add_camera_ids(id);
  p.set_published_through_ns(state.published_through_ns);
  p.set_outputs(state.outputs);
  p.set_calibration_version(state.calibration_version);
  p.set_next_image_stamp_ns(state.next_image_stamp_ns);
  for (const auto& [camera, versions] : state.calibrations) {
    proto::CameraCalibrations* c = p.add_calibrations();
    c->set_camera_id(camera);
    for (uint32_t v : versions) c->add_versions(v);
  }
  return p.SerializeAsString();
}

std::optional<RunState> ParseRunState(const std::string& bytes, const std::vector<std::string>& camera_ids,
                                      std::string* problem) {
  proto::FusionState p;
  if (!p.ParseFromString(bytes)) {
    *problem = "does not parse as a fusion_node state";
    return std::nullopt;
  }
  if (!std::equal(p.camera_ids().begin(), p.camera_ids().end(), camera_ids.begin(), camera_ids.end())) {
    *problem = "a state of another rig (its cameras differ from this rig's)";
    return std::nullopt;
  }
  RunState s;
  s.published_through_ns = p.published_through_ns();
  s.outputs = p.outputs();
  s.calibration_version = p.calibration_version();
  s.next_image_stamp_ns = p.next_image_stamp_ns();
  for (const proto::CameraCalibrations& c : p.calibrations()) {
    if (std::find(camera_ids.begin(), camera_ids.end(), c.camera_id()) == camera_ids.end()) {
      *problem = "calibration versions of camera '" + c.camera_id() + "', which the rig lacks";
      return std::nullopt;
    }
    s.calibrations[c.camera_id()].insert(c.versions().begin(), c.versions().end());
  }
  if (s.published_through_ns < 0 || s.next_image_stamp_ns < 0) {
    *problem = "a negative stamp";
    return std::nullopt;
  }
  return s;
}

}  // namespace asparagus::fusion

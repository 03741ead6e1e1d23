#include "sim/truth.h"

#include "common/rig.h"

namespace asparagus::sim {
namespace {

config::Vector3 ToProto(const Eigen::Vector3d& v) {
  config::Vector3 out;
  out.set_x(v.x());
  out.set_y(v.y());
  out.set_z(v.z());
  return out;
}

}  // namespace

truth::Object ToProto(const Object& o) {
  truth::Object out;
  out.set_id(o.id);
  out.set_kind(static_cast<truth::ObjectKind>(o.kind));
  out.set_clump_id(o.clump_id);
  *out.mutable_base_field_m() = ToProto(o.base_field);
  *out.mutable_tip_field_m() = ToProto(o.tip_field);
  out.set_length_m(o.length_m);
  out.set_height_m(o.height_m);
  out.set_lean_rad(o.lean_rad);
  out.set_lean_azimuth_rad(o.lean_azimuth_rad);
  out.set_diameter_m(o.diameter_m);
  out.set_harvest_class(static_cast<truth::HarvestClass>(o.harvest));
  return out;
}

truth::Frame ToProto(const FrameState& f, const config::Rig& rig) {
  truth::Frame out;
  out.set_frame_index(f.index);
  out.set_trigger_stamp_ns(f.stamp_ns);
  *out.mutable_t_field_rig() = ToConfigPose(f.T_field_rig);
  for (int c = 0; c < rig.camera_size(); ++c) {
    truth::CameraState* cam = out.add_camera();
    cam->set_camera_id(rig.camera(c).id());
    *cam->mutable_t_rig_cam() = ToConfigPose(f.T_rig_cam.at(c));
    cam->set_delivered(c >= static_cast<int>(f.delivered.size()) || f.delivered[c]);
  }
  if (f.T_rig_board) *out.mutable_t_rig_board() = ToConfigPose(*f.T_rig_board);
  return out;
}

truth::Truth MakeTruth(const Simulation& sim) {
  truth::Truth out;
  out.set_preset(sim.options.preset);
  out.set_seed(sim.options.seed);
  for (const Object& o : sim.scene.objects) *out.add_object() = ToProto(o);
  for (const FrameState& f : sim.frames) *out.add_frame() = ToProto(f, sim.rig);
  if (sim.options.board_sequence && sim.options.render.board) {
    const Board& b = *sim.options.render.board;
    out.mutable_board()->set_inner_corners_cols(b.inner_cols);
    out.mutable_board()->set_inner_corners_rows(b.inner_rows);
    out.mutable_board()->set_square_m(b.square_m);
  }
  return out;
}

}  // namespace asparagus::sim

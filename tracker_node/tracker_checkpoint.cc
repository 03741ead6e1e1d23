// Tracker::Save / Restore and TrackerOptions::Key: the tracker's state as tracker_checkpoint.proto.
#include <cinttypes>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "tracker_node/internal/kalman_stages.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_checkpoint.pb.h"

namespace asparagus::tracker {
namespace {

template <typename Matrix, typename Repeated>
void Put(const Matrix& m, Repeated* out) {
  for (int i = 0; i < m.size(); ++i) out->Add(m.data()[i]);
}

template <typename Matrix, typename Repeated>
Matrix Get(const Repeated& in, const char* what) {
  Matrix m;
  if (in.size() != m.size()) {
    throw std::invalid_argument(std::string("tracker state: ") + what + " has " + std::to_string(in.size()) +
                                " values, expected " + std::to_string(m.size()));
  }
  for (int i = 0; i < m.size(); ++i) m.data()[i] = in.Get(i);
  return m;
}

// Every field of `m` (scalars and enums: the options' messages hold no others), one
// "prefix.name=value" line each in field order, an unset field at its default so that stating a
// default and leaving it out give one key; doubles exact (%a).
void AppendKey(const google::protobuf::Message& m, const std::string& prefix, std::string* out) {
  namespace pb = google::protobuf;
  const pb::Descriptor* d = m.GetDescriptor();
  const pb::Reflection* r = m.GetReflection();
  char value[64];
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_DOUBLE: std::snprintf(value, sizeof value, "%a", r->GetDouble(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_UINT32: std::snprintf(value, sizeof value, "%" PRIu32, r->GetUInt32(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_ENUM: std::snprintf(value, sizeof value, "%s", r->GetEnum(m, f)->name().c_str()); break;
      default: throw std::logic_error("TrackerOptions::Key: field " + f->full_name() + " has a type the key does not print");
    }
    *out += prefix + f->name() + "=" + value + "\n";
  }
}

// The first line where two keys differ, for the error.
std::string FirstDifference(const std::string& saved, const std::string& ours) {
  std::istringstream a(saved), b(ours);
  std::string la, lb;
  while (true) {
    const bool more_a = static_cast<bool>(std::getline(a, la)), more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a && !more_b) return "";
    if (la != lb || more_a != more_b) {
      return "saved '" + (more_a ? la : std::string("(nothing)")) + "', configured '" +
             (more_b ? lb : std::string("(nothing)")) + "'";
    }
  }
}

proto::GroundGrid ToProto(const GroundGrid& g) {
  proto::GroundGrid p;
  p.set_origin_x_m(g.origin_x_m);
  p.set_origin_y_m(g.origin_y_m);
  p.set_resolution_m_per_px(g.resolution_m_per_px);
  p.set_width_px(g.width_px);
  p.set_height_px(g.height_px);
  return p;
}

GroundGrid FromProto(const proto::GroundGrid& p) {
  GroundGrid g;
  g.origin_x_m = p.origin_x_m();
  g.origin_y_m = p.origin_y_m();
  g.resolution_m_per_px = p.resolution_m_per_px();
  g.width_px = p.width_px();
  g.height_px = p.height_px();
  return g;
}

internal::KalmanTrack FromProto(const proto::KalmanTrack& p) {
  internal::KalmanTrack t;
  t.id = p.id();
  t.x = Get<Eigen::Vector3d>(p.x(), "track.x");
  t.P = Get<Eigen::Matrix3d>(p.p(), "track.p");
  if (p.state() < static_cast<int>(TrackState::kTentative) || p.state() > static_cast<int>(TrackState::kDecided)) {
    throw std::invalid_argument("tracker state: track " + std::to_string(p.id()) + " has state " +
                                std::to_string(p.state()));
  }
  t.state = static_cast<TrackState>(p.state());
  t.decision = static_cast<Decision>(p.decision());
  t.associated = p.associated();
  t.missed = p.missed();
  t.age = p.age();
  t.height_floor_m = p.height_floor_m();
  return t;
}

}  // namespace

std::string TrackerOptions::Key() const {
  std::string out;
  AppendKey(ego_motion, "ego_motion.", &out);
  AppendKey(tracking, "tracking.", &out);
  char line[128];
  auto d = [&](const char* name, double v) {
    std::snprintf(line, sizeof line, "rig.%s=%a\n", name, v);
    out += line;
  };
  d("harvest_min_m", rig.harvest_min_m);
  d("harvest_max_m", rig.harvest_max_m);
  d("cutter_x_m", rig.cutter_x_m);
  d("cut_height_m", rig.cut_height_m);
  d("cycle_time_s", rig.cycle_time_s);
  d("view_x_min_m", rig.view_x_min_m);
  d("view_x_max_m", rig.view_x_max_m);
  return out;
}

proto::TrackerState Tracker::Save() const {
  proto::TrackerState s;
  s.set_options_key(options_.Key());
  if (last_stamp_) s.set_last_stamp_ns(*last_stamp_);
  Put(T_field_rig_.matrix(), s.mutable_t_field_rig());
  Put(velocity_m_s_, s.mutable_velocity_m_s());
  s.set_have_velocity(have_velocity_);
  Put(since_image_m_, s.mutable_since_image_m());
  for (const internal::KalmanTrack& t : tracks_) {
    proto::KalmanTrack* p = s.add_tracks();
    p->set_id(t.id);
    Put(t.x, p->mutable_x());
    Put(t.P, p->mutable_p());
    p->set_state(static_cast<int>(t.state));
    p->set_decision(static_cast<int>(t.decision));
    p->set_associated(t.associated);
    p->set_missed(t.missed);
    p->set_age(t.age);
    p->set_height_floor_m(t.height_floor_m);
  }
  s.set_next_id(next_id_);
  for (const Eigen::Vector2d& c : scheduled_cuts_field_) Put(c, s.mutable_scheduled_cuts_field());
  for (const OdometryGate::Pair& pair : odometry_gate_.pairs()) {
    proto::GatePair* p = s.add_odometry_gate();
    Put(pair.first, p->mutable_difference_m());
    Put(pair.second, p->mutable_covariance_m2());
  }
  const GroundImage& previous = flow_.previous();
  proto::Flow* flow = s.mutable_flow();
  flow->set_have_previous(!previous.image.empty());
  if (!previous.image.empty()) {
    *flow->mutable_grid() = ToProto(previous.grid);
    const cv::Mat image = previous.image.isContinuous() ? previous.image : previous.image.clone();
    flow->set_previous_image(image.data, image.total());
  }
  return s;
}

void Tracker::StartIdsAt(uint64_t first) {
  if (last_stamp_ || first == 0) throw std::invalid_argument("Tracker::StartIdsAt: only before the first step, from 1 on");
  next_id_ = first;
}

void Tracker::Restore(const proto::TrackerState& s) {
  if (last_stamp_) throw std::invalid_argument("Tracker::Restore: this tracker has already stepped");
  const std::string difference = FirstDifference(s.options_key(), options_.Key());
  if (!difference.empty()) {
    throw std::invalid_argument("the checkpoint was written with other tracker options or another rig: " + difference);
  }
  // Everything is read into locals first: a malformed state changes nothing.
  Pose3 T_field_rig;
  T_field_rig.matrix() = Get<Eigen::Matrix4d>(s.t_field_rig(), "t_field_rig");
  const Eigen::Vector2d velocity = Get<Eigen::Vector2d>(s.velocity_m_s(), "velocity_m_s");
  const Eigen::Vector2d since_image = Get<Eigen::Vector2d>(s.since_image_m(), "since_image_m");
  std::vector<internal::KalmanTrack> tracks;
  for (const proto::KalmanTrack& p : s.tracks()) tracks.push_back(FromProto(p));
  if (s.scheduled_cuts_field_size() % 2 != 0) throw std::invalid_argument("tracker state: scheduled_cuts_field has an odd count");
  std::vector<Eigen::Vector2d> cuts;
  for (int k = 0; k + 1 < s.scheduled_cuts_field_size(); k += 2) {
    cuts.emplace_back(s.scheduled_cuts_field(k), s.scheduled_cuts_field(k + 1));
  }
  std::deque<OdometryGate::Pair> pairs;
  for (const proto::GatePair& p : s.odometry_gate()) {
    pairs.emplace_back(Get<Eigen::Vector2d>(p.difference_m(), "odometry_gate.difference_m"),
                       Get<Eigen::Matrix2d>(p.covariance_m2(), "odometry_gate.covariance_m2"));
  }
  FlowEgoMotion flow(options_.ego_motion);
  if (s.flow().have_previous()) {
    GroundImage previous;
    previous.grid = FromProto(s.flow().grid());
    const std::string& bytes = s.flow().previous_image();
    if (previous.grid.width_px <= 0 || previous.grid.height_px <= 0 ||
        bytes.size() != static_cast<size_t>(previous.grid.width_px) * static_cast<size_t>(previous.grid.height_px)) {
      throw std::invalid_argument("tracker state: the flow's previous image has " + std::to_string(bytes.size()) +
                                  " bytes for a " + std::to_string(previous.grid.width_px) + "x" +
                                  std::to_string(previous.grid.height_px) + " grid");
    }
    previous.image = cv::Mat(previous.grid.height_px, previous.grid.width_px, CV_8UC1,
                             const_cast<char*>(bytes.data()));
    flow.RestorePrevious(previous);  // copies the image
  }
  OdometryGate gate(options_.ego_motion.odometry_gate_chi2(), static_cast<int>(options_.ego_motion.odometry_gate_steps()));
  gate.Restore(std::move(pairs));

  flow_ = std::move(flow);
  odometry_gate_ = std::move(gate);
  if (s.has_last_stamp_ns()) last_stamp_ = s.last_stamp_ns();
  T_field_rig_ = T_field_rig;
  velocity_m_s_ = velocity;
  have_velocity_ = s.have_velocity();
  since_image_m_ = since_image;
  tracks_ = std::move(tracks);
  next_id_ = s.next_id();
  scheduled_cuts_field_ = std::move(cuts);
}

}  // namespace asparagus::tracker

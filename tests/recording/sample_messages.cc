#include "tests/recording/sample_messages.h"

#include <cstdio>

namespace asparagus::testing {
namespace {

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

std::string At(const std::string& path, size_t i) { return path + "." + std::to_string(i); }

std_msgs::msg::Header Header(Fields& f, const std::string& path, int k, const std::string& frame) {
  std_msgs::msg::Header h;
  h.stamp().sec(static_cast<int32_t>(f.I(path + ".stamp.sec", 1000 + k)));
  h.stamp().nanosec(static_cast<uint32_t>(f.I(path + ".stamp.nanosec", 123456789 - k)));
  h.frame_id(f.S(path + ".frame_id", frame));
  return h;
}

geometry_msgs::msg::Point Point(Fields& f, const std::string& path, double x, double y, double z) {
  geometry_msgs::msg::Point p;
  p.x(f.D(path + ".x", x));
  p.y(f.D(path + ".y", y));
  p.z(f.D(path + ".z", z));
  return p;
}

geometry_msgs::msg::Pose Pose(Fields& f, const std::string& path, double k) {
  geometry_msgs::msg::Pose p;
  p.position(Point(f, path + ".position", k, k + 1, k + 2));
  p.orientation().x(f.D(path + ".orientation.x", 0.1 * k));
  p.orientation().y(f.D(path + ".orientation.y", 0.2 * k));
  p.orientation().z(f.D(path + ".orientation.z", 0.3 * k));
  p.orientation().w(f.D(path + ".orientation.w", 0.4 * k));
  return p;
}

template <size_t N>
void Doubles(Fields& f, const std::string& path, std::array<double, N>& out, double first, double step) {
  for (size_t i = 0; i < N; ++i) out[i] = f.D(At(path, i), first + step * static_cast<double>(i));
}

// A byte sequence of `n` bytes, content a function of k; its length and three bytes recorded.
std::vector<uint8_t> Bytes(Fields& f, const std::string& path, size_t n, int k) {
  std::vector<uint8_t> b(n);
  for (size_t i = 0; i < n; ++i) b[i] = static_cast<uint8_t>((i * 31 + static_cast<size_t>(k)) % 251);
  f.I(path + ".length", static_cast<int64_t>(n));
  for (size_t i : {size_t{0}, n / 2, n - 1}) f.I(At(path, i), b[i]);
  return b;
}

}  // namespace

double Fields::D(const std::string& path, double v) {
  values_.emplace_back(path, Number(v));
  return v;
}
float Fields::F(const std::string& path, float v) {
  values_.emplace_back(path, Number(static_cast<double>(v)));
  return v;
}
int64_t Fields::I(const std::string& path, int64_t v) {
  values_.emplace_back(path, std::to_string(v));
  return v;
}
uint64_t Fields::U64(const std::string& path, uint64_t v) {
  values_.emplace_back(path, Quote(std::to_string(v)));
  return v;
}
std::string Fields::S(const std::string& path, const std::string& v) {
  values_.emplace_back(path, Quote(v));
  return v;
}
bool Fields::B(const std::string& path, bool v) {
  values_.emplace_back(path, v ? "true" : "false");
  return v;
}

std::string Fields::Json() const {
  std::string out = "{";
  for (const auto& [path, value] : values_) out += (out.size() > 1 ? ", " : "") + Quote(path) + ": " + value;
  return out + "}";
}

void Expectations::Topic(const std::string& topic, const std::string& key, int min_count, int max_count,
                         bool ignore_others) {
  PerTopic& t = topics_[topic];
  t.key = key;
  t.min_count = min_count;
  t.max_count = max_count;
  t.ignore_others = ignore_others;
}

Fields& Expectations::Add(const std::string& topic) { return topics_[topic].messages.emplace_back(); }

std::string Expectations::Json() const {
  std::string out = "{\"topics\": {";
  bool first = true;
  for (const auto& [topic, t] : topics_) {
    out += (first ? "\n  " : ",\n  ") + Quote(topic) + ": {\"key\": " + Quote(t.key) +
           ", \"min_count\": " + std::to_string(t.min_count) + ", \"max_count\": " + std::to_string(t.max_count) +
           ", \"ignore_others\": " + (t.ignore_others ? "true" : "false") + ", \"messages\": [";
    for (size_t i = 0; i < t.messages.size(); ++i) out += (i ? ", " : "") + t.messages[i].Json();
    out += "]}";
    first = false;
  }
  return out + "\n}}\n";
}

asparagus_msgs::msg::GroundTile MakeTile(int k, Fields& f) {
  asparagus_msgs::msg::GroundTile t;
  t.header(Header(f, "header", k, "rig"));
  t.camera_id(f.S("camera_id", "cam" + std::to_string(k % 3)));
  t.frame_index(f.U64("frame_index", 9000000000ull + static_cast<uint64_t>(k)));
  t.calibration_version(static_cast<uint32_t>(f.I("calibration_version", 7 + k)));
  t.region().origin_x_m(f.D("region.origin_x_m", -0.5 + 0.001 * k));
  t.region().origin_y_m(f.D("region.origin_y_m", -0.4));
  t.region().resolution_m_per_px(f.D("region.resolution_m_per_px", 0.001));
  t.region().width_px(static_cast<uint32_t>(f.I("region.width_px", 1000)));
  t.region().height_px(static_cast<uint32_t>(f.I("region.height_px", 600)));
  t.camera_position_rig(Point(f, "camera_position_rig", -0.3, 0.25, 0.62));
  t.data(Bytes(f, "data", 1000 * 600, k));
  t.seen().resize(2);
  f.I("seen.length", 2);
  for (size_t i = 0; i < 2; ++i) {
    t.seen()[i].v(static_cast<uint16_t>(f.I(At("seen", i) + ".v", 3)));
    t.seen()[i].begin(static_cast<uint16_t>(f.I(At("seen", i) + ".begin", 10 + 600 * static_cast<int64_t>(i))));
    t.seen()[i].end(static_cast<uint16_t>(f.I(At("seen", i) + ".end", 400 + 600 * static_cast<int64_t>(i))));
  }
  t.working_threshold(static_cast<uint8_t>(f.I("working_threshold", 217)));
  return t;
}

sensor_msgs::msg::Image MakeGroundImage(int k, Fields& f) {
  sensor_msgs::msg::Image m;
  m.header(Header(f, "header", k, "rig"));
  m.height(static_cast<uint32_t>(f.I("height", 80)));
  m.width(static_cast<uint32_t>(f.I("width", 100)));
  m.encoding(f.S("encoding", "mono8"));
  m.is_bigendian(static_cast<uint8_t>(f.I("is_bigendian", 1)));
  m.step(static_cast<uint32_t>(f.I("step", 100)));
  m.data(Bytes(f, "data", 8000, k));
  return m;
}

asparagus_msgs::msg::HypothesisArray MakeHypotheses(int k, Fields& f) {
  asparagus_msgs::msg::HypothesisArray a;
  a.header(Header(f, "header", k, "rig"));
  a.calibration_version(static_cast<uint32_t>(f.I("calibration_version", 3)));
  a.camera_ids({f.S("camera_ids.0", "cam0"), f.S("camera_ids.1", "cam2")});
  a.ground_image_published(f.B("ground_image_published", true));
  f.I("hypotheses.length", 2);
  for (size_t i = 0; i < 2; ++i) {
    const std::string p = At("hypotheses", i);
    asparagus_msgs::msg::Hypothesis h;
    h.base_rig(Point(f, p + ".base_rig", 0.01 * i + k, -0.02 * i, 0));
    Doubles(f, p + ".base_covariance", h.base_covariance(), 1e-6 * (i + 1), 2e-7);
    h.stem_length_m(f.D(p + ".stem_length_m", 0.21 + 0.01 * i));
    h.stem_length_variance_m2(f.D(p + ".stem_length_variance_m2", 4e-5));
    h.stem_length_is_lower_bound(f.B(p + ".stem_length_is_lower_bound", i == 1));
    h.score(f.D(p + ".score", 0.3 + i));
    h.camera_ids({f.S(p + ".camera_ids.0", "cam1")});
    a.hypotheses().push_back(h);
  }
  return a;
}

asparagus_msgs::msg::TrackArray MakeTracks(int k, Fields& f) {
  asparagus_msgs::msg::TrackArray a;
  a.header(Header(f, "header", k, "field"));
  a.T_field_rig(Pose(f, "T_field_rig", 2 + k));
  asparagus_msgs::msg::Track t;
  t.id(f.U64("tracks.0.id", 1ull << 60));
  t.state(static_cast<uint8_t>(f.I("tracks.0.state", asparagus_msgs::msg::Track_Constants::CONFIRMED)));
  t.base_field(Point(f, "tracks.0.base_field", 3.1, 0.2, 0));
  t.base_rig(Point(f, "tracks.0.base_rig", 0.1, 0.2, 0));
  Doubles(f, "tracks.0.base_covariance", t.base_covariance(), 1, 1);
  t.stem_length_m(f.D("tracks.0.stem_length_m", 0.24));
  t.stem_length_variance_m2(f.D("tracks.0.stem_length_variance_m2", 1e-5));
  t.associated_frames(static_cast<uint32_t>(f.I("tracks.0.associated_frames", 12)));
  t.missed_frames(static_cast<uint32_t>(f.I("tracks.0.missed_frames", 2)));
  t.decision(static_cast<uint8_t>(f.I("tracks.0.decision", asparagus_msgs::msg::HarvestTarget_Constants::HARVEST)));
  a.tracks().push_back(t);
  f.I("tracks.length", 1);
  return a;
}

asparagus_msgs::msg::HarvestTarget MakeTarget(int k, Fields& f) {
  asparagus_msgs::msg::HarvestTarget t;
  t.header(Header(f, "header", k, "rig"));
  t.track_id(f.U64("track_id", 77 + static_cast<uint64_t>(k)));
  t.decision(static_cast<uint8_t>(f.I("decision", asparagus_msgs::msg::HarvestTarget_Constants::DISCARD)));
  t.cut_point_rig(Point(f, "cut_point_rig", -0.2, 0.05, 0.02));
  t.cut_point_field(Point(f, "cut_point_field", 5.3, 0.05, 0.02));
  t.stem_length_m(f.D("stem_length_m", 0.27));
  t.stem_length_sigma_m(f.D("stem_length_sigma_m", 0.003));
  Doubles(f, "base_covariance", t.base_covariance(), 1e-6, 0);
  t.expected_at_cutter().sec(static_cast<int32_t>(f.I("expected_at_cutter.sec", 12)));
  t.expected_at_cutter().nanosec(static_cast<uint32_t>(f.I("expected_at_cutter.nanosec", 500000000)));
  t.uncertain(f.B("uncertain", true));
  t.reachable(f.B("reachable", false));
  return t;
}

asparagus_msgs::msg::RigCalibration MakeCalibration(int k, Fields& f) {
  asparagus_msgs::msg::RigCalibration calib;
  calib.header(Header(f, "header", k, "rig"));
  calib.version(static_cast<uint32_t>(f.I("version", 5 + k)));
  f.I("cameras.length", 2);
  for (size_t i = 0; i < 2; ++i) {
    const std::string p = At("cameras", i);
    asparagus_msgs::msg::CameraCalibration c;
    c.camera_id(f.S(p + ".camera_id", "cam" + std::to_string(i)));
    c.width_px(static_cast<uint32_t>(f.I(p + ".width_px", 2048)));
    c.height_px(static_cast<uint32_t>(f.I(p + ".height_px", 1536)));
    c.fx_px(f.D(p + ".fx_px", 1800.5 + i));
    c.fy_px(f.D(p + ".fy_px", 1801.25 + i));
    c.cx_px(f.D(p + ".cx_px", 1024.5));
    c.cy_px(f.D(p + ".cy_px", 768.25));
    Doubles(f, p + ".distortion", c.distortion(), -0.1, 0.03);
    c.T_rig_cam(Pose(f, p + ".T_rig_cam", static_cast<double>(i) + 1));
    c.reprojection_rms_px(f.D(p + ".reprojection_rms_px", 0.3 + i));
    calib.cameras().push_back(c);
  }
  calib.ground_plane().frame_id(f.S("ground_plane.frame_id", "cam0"));
  calib.ground_plane().a(f.D("ground_plane.a", 0.01));
  calib.ground_plane().b(f.D("ground_plane.b", -0.02));
  calib.ground_plane().c(f.D("ground_plane.c", 0.61));
  calib.ground_plane().residual_rms_m(f.D("ground_plane.residual_rms_m", 0.0004));
  calib.ground_plane().points_used(static_cast<uint32_t>(f.I("ground_plane.points_used", 1234)));
  calib.reprojection_rms_px(f.D("reprojection_rms_px", 0.41));
  calib.apply_from().sec(static_cast<int32_t>(f.I("apply_from.sec", 1000 + k)));
  calib.apply_from().nanosec(static_cast<uint32_t>(f.I("apply_from.nanosec", 18181818)));
  return calib;
}

asparagus_msgs::msg::CalibFeatures MakeCalibFeatures(int k, Fields& f) {
  asparagus_msgs::msg::CalibFeatures m;
  m.header(Header(f, "header", k, "cam1"));
  m.camera_id(f.S("camera_id", "cam1"));
  m.image_width_px(static_cast<uint32_t>(f.I("image_width_px", 2048)));
  m.image_height_px(static_cast<uint32_t>(f.I("image_height_px", 1536)));
  f.I("keypoints.length", 3);
  for (size_t i = 0; i < 3; ++i) {
    const std::string p = At("keypoints", i);
    asparagus_msgs::msg::Keypoint kp;
    kp.x_px(f.F(p + ".x_px", 10.5f + static_cast<float>(i)));
    kp.y_px(f.F(p + ".y_px", 20.1f + static_cast<float>(i)));
    kp.size_px(f.F(p + ".size_px", 31));
    kp.angle_rad(f.F(p + ".angle_rad", 0.7f));
    kp.response(f.F(p + ".response", 0.001f * static_cast<float>(i)));
    m.keypoints().push_back(kp);
  }
  m.descriptor_type(f.S("descriptor_type", "orb"));
  m.descriptor_bytes(static_cast<uint32_t>(f.I("descriptor_bytes", 32)));
  m.descriptors(Bytes(f, "descriptors", 96, k));
  return m;
}

geometry_msgs::msg::TwistWithCovarianceStamped MakeOdometry(int k, Fields& f) {
  geometry_msgs::msg::TwistWithCovarianceStamped m;
  m.header(Header(f, "header", k, "rig"));
  m.twist().twist().linear().x(f.D("twist.twist.linear.x", 1.5 + k));
  m.twist().twist().linear().y(f.D("twist.twist.linear.y", 0.01));
  m.twist().twist().linear().z(f.D("twist.twist.linear.z", -0.02));
  m.twist().twist().angular().x(f.D("twist.twist.angular.x", 0.001));
  m.twist().twist().angular().y(f.D("twist.twist.angular.y", 0.002));
  m.twist().twist().angular().z(f.D("twist.twist.angular.z", 0.003));
  Doubles(f, "twist.covariance", m.twist().covariance(), 0, 0.01);
  return m;
}

asparagus_msgs::msg::Progress MakeProgress(int k, Fields& f) {
  asparagus_msgs::msg::Progress p;
  p.header(Header(f, "header", k, ""));
  p.node(f.S("node", "fusion_node"));
  p.calibration_version(static_cast<uint32_t>(f.I("calibration_version", 4)));
  p.inputs(f.U64("inputs", (1ull << 40) + static_cast<uint64_t>(k)));
  p.outputs(f.U64("outputs", 3 * static_cast<uint64_t>(k)));
  return p;
}

asparagus_msgs::msg::Trigger MakeTrigger(int k, Fields& f) {
  asparagus_msgs::msg::Trigger t;
  t.header(Header(f, "header", k, ""));
  t.index(f.U64("index", 500 + static_cast<uint64_t>(k)));
  t.camera_ids({f.S("camera_ids.0", "cam0"), f.S("camera_ids.1", "cam2")});
  f.I("camera_ids.length", 2);
  return t;
}

diagnostic_msgs::msg::DiagnosticArray MakeDiagnostics(int k, Fields& f) {
  diagnostic_msgs::msg::DiagnosticArray a;
  a.header(Header(f, "header", k, ""));
  diagnostic_msgs::msg::DiagnosticStatus s;
  s.level(static_cast<uint8_t>(f.I("status.0.level", diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN)));
  s.name(f.S("status.0.name", "node_" + std::to_string(k)));
  s.message(f.S("status.0.message", "degraded: 2 dropped frames"));
  s.hardware_id(f.S("status.0.hardware_id", "SIM-CAM-1"));
  diagnostic_msgs::msg::KeyValue kv;
  kv.key(f.S("status.0.values.0.key", "frame_rate_hz"));
  kv.value(f.S("status.0.values.0.value", "54.9"));
  s.values().push_back(kv);
  a.status().push_back(s);
  f.I("status.length", 1);
  return a;
}

}  // namespace asparagus::testing

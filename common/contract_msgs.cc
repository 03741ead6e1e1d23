#include "common/contract_msgs.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "common/msg_conversions.h"

namespace asparagus {
namespace {

std::array<double, 4> ToArray(const Eigen::Matrix2d& m) { return {m(0, 0), m(0, 1), m(1, 0), m(1, 1)}; }

Eigen::Matrix2d FromArray(const std::array<double, 4>& a) {
  Eigen::Matrix2d m;
  m << a[0], a[1], a[2], a[3];
  return m;
}

constexpr double kUnmeasuredVariance = 1e6;

std_msgs::msg::Header Header(TimeNs stamp_ns, const char* frame_id) {
  std_msgs::msg::Header h;
  h.stamp(ToMsgTime(stamp_ns));
  h.frame_id(frame_id);
  return h;
}

geometry_msgs::msg::Point Point2(const Eigen::Vector2d& p) { return ToMsgPoint({p.x(), p.y(), 0}); }
Eigen::Vector2d FromPoint2(const geometry_msgs::msg::Point& p) { return {p.x(), p.y()}; }

asparagus_msgs::msg::Hypothesis ToMsg(const Hypothesis& h) {
  asparagus_msgs::msg::Hypothesis m;
  m.base_rig(Point2(h.base_rig));
  m.base_covariance(ToArray(h.base_covariance_m2));
  m.stem_length_m(h.stem_length_m);
  m.stem_length_variance_m2(h.stem_length_variance_m2);
  m.stem_length_is_lower_bound(h.stem_length_is_lower_bound);
  m.score(h.score);
  m.camera_ids(h.camera_ids);
  return m;
}

Hypothesis FromMsg(const asparagus_msgs::msg::Hypothesis& m) {
  Hypothesis h;
  h.base_rig = FromPoint2(m.base_rig());
  h.base_covariance_m2 = FromArray(m.base_covariance());
  h.stem_length_m = m.stem_length_m();
  h.stem_length_variance_m2 = m.stem_length_variance_m2();
  h.stem_length_is_lower_bound = m.stem_length_is_lower_bound();
  h.score = m.score();
  h.camera_ids = m.camera_ids();
  return h;
}

asparagus_msgs::msg::Track ToMsg(const Track& t) {
  asparagus_msgs::msg::Track m;
  m.id(t.id);
  m.state(static_cast<uint8_t>(t.state));
  m.base_field(Point2(t.base_field));
  m.base_rig(Point2(t.base_rig));
  m.base_covariance(ToArray(t.base_covariance_m2));
  m.stem_length_m(t.stem_length_m);
  m.stem_length_variance_m2(t.stem_length_variance_m2);
  m.associated_frames(static_cast<uint32_t>(t.associated_frames));
  m.missed_frames(static_cast<uint32_t>(t.missed_frames));
  m.decision(static_cast<uint8_t>(t.decision));
  return m;
}

Track FromMsg(const asparagus_msgs::msg::Track& m) {
  Track t;
  t.id = m.id();
  t.state = static_cast<TrackState>(m.state());
  t.base_field = FromPoint2(m.base_field());
  t.base_rig = FromPoint2(m.base_rig());
  t.base_covariance_m2 = FromArray(m.base_covariance());
  t.stem_length_m = m.stem_length_m();
  t.stem_length_variance_m2 = m.stem_length_variance_m2();
  t.associated_frames = static_cast<int>(m.associated_frames());
  t.missed_frames = static_cast<int>(m.missed_frames());
  t.decision = static_cast<Decision>(m.decision());
  return t;
}

// Throws std::invalid_argument on a focal length or size no camera has, naming the camera.
CameraModel ToCameraModel(const asparagus_msgs::msg::CameraCalibration& c) {
  const bool finite = std::isfinite(c.fx_px()) && std::isfinite(c.fy_px()) && std::isfinite(c.cx_px()) &&
                      std::isfinite(c.cy_px());
  if (!finite || c.fx_px() <= 0 || c.fy_px() <= 0 || c.width_px() == 0 || c.height_px() == 0) {
    throw std::invalid_argument("calibration of camera '" + c.camera_id() + "' has a bad focal length or size");
  }
  CameraModel m;
  m.width_px = static_cast<int>(c.width_px());
  m.height_px = static_cast<int>(c.height_px());
  m.fx_px = c.fx_px();
  m.fy_px = c.fy_px();
  m.cx_px = c.cx_px();
  m.cy_px = c.cy_px();
  for (int i = 0; i < 5; ++i) {
    if (!std::isfinite(c.distortion()[i])) {
      throw std::invalid_argument("calibration of camera '" + c.camera_id() + "' has a non-finite distortion");
    }
    m.distortion[i] = c.distortion()[i];
  }
  return m;
}

asparagus_msgs::msg::CameraCalibration ToMsg(const CameraCalibration& c) {
  asparagus_msgs::msg::CameraCalibration m;
  m.camera_id(c.camera_id);
  m.width_px(static_cast<uint32_t>(c.model.width_px));
  m.height_px(static_cast<uint32_t>(c.model.height_px));
  m.fx_px(c.model.fx_px);
  m.fy_px(c.model.fy_px);
  m.cx_px(c.model.cx_px);
  m.cy_px(c.model.cy_px);
  for (size_t i = 0; i < 5; ++i) m.distortion()[i] = c.model.distortion[i];
  m.T_rig_cam(ToMsgPose(c.T_rig_cam));
  m.reprojection_rms_px(c.reprojection_rms_px);
  return m;
}

CameraCalibration FromMsg(const asparagus_msgs::msg::CameraCalibration& m, uint32_t version) {
  CameraCalibration c;
  c.camera_id = m.camera_id();
  c.model = ToCameraModel(m);
  c.T_rig_cam = FromMsgPose(m.T_rig_cam());
  c.calibration_version = version;
  c.reprojection_rms_px = m.reprojection_rms_px();
  return c;
}

}  // namespace

asparagus_msgs::msg::GroundTile ToMsg(const GroundTile& tile) {
  asparagus_msgs::msg::GroundTile m;
  ToMsg(tile, &m);
  return m;
}

void ToMsg(const GroundTile& tile, asparagus_msgs::msg::GroundTile* out) {
  asparagus_msgs::msg::GroundTile& m = *out;
  m.header(Header(tile.trigger_stamp_ns, "rig"));
  m.camera_id(tile.camera_id);
  m.frame_index(tile.frame_index);
  m.calibration_version(tile.calibration_version);
  m.region().origin_x_m(tile.grid.origin_x_m);
  m.region().origin_y_m(tile.grid.origin_y_m);
  m.region().resolution_m_per_px(tile.grid.resolution_m_per_px);
  m.region().width_px(static_cast<uint32_t>(tile.grid.width_px));
  m.region().height_px(static_cast<uint32_t>(tile.grid.height_px));
  m.camera_position_rig(ToMsgPoint(tile.camera_position_rig));
  const cv::Mat& d = tile.probability;
  m.data().resize(d.total());
  for (int r = 0; r < d.rows; ++r) std::memcpy(m.data().data() + r * d.cols, d.ptr(r), d.cols);
  m.seen().resize(tile.footprint.spans.size());
  for (size_t i = 0; i < tile.footprint.spans.size(); ++i) {
    const PixelSpan& s = tile.footprint.spans[i];
    m.seen()[i].v(s.v);
    m.seen()[i].begin(s.begin);
    m.seen()[i].end(s.end);
  }
  m.working_threshold(tile.working_threshold);
}

GroundTile FromMsg(const asparagus_msgs::msg::GroundTile& m) {
  GroundTile t;
  t.camera_id = m.camera_id();
  t.trigger_stamp_ns = FromMsgTime(m.header().stamp());
  t.frame_index = m.frame_index();
  t.calibration_version = m.calibration_version();
  t.grid.origin_x_m = m.region().origin_x_m();
  t.grid.origin_y_m = m.region().origin_y_m();
  t.grid.resolution_m_per_px = m.region().resolution_m_per_px();
  t.grid.width_px = static_cast<int>(m.region().width_px());
  t.grid.height_px = static_cast<int>(m.region().height_px());
  t.camera_position_rig = FromMsgPoint(m.camera_position_rig());
  const std::vector<uint8_t>& data = m.data();
  if (!data.empty()) {
    const bool fits = static_cast<uint64_t>(m.region().width_px()) * m.region().height_px() == data.size();
    const cv::Mat wrapped = fits ? cv::Mat(t.grid.height_px, t.grid.width_px, CV_8UC1, const_cast<uint8_t*>(data.data()))
                                 : cv::Mat(1, static_cast<int>(data.size()), CV_8UC1, const_cast<uint8_t*>(data.data()));
    t.probability = wrapped.clone();
  }
  t.footprint.spans.reserve(m.seen().size());
  for (const auto& s : m.seen()) t.footprint.spans.push_back({s.v(), s.begin(), s.end()});
  t.working_threshold = m.working_threshold();
  return t;
}

asparagus_msgs::msg::HypothesisArray ToMsg(const HypothesisArray& a) {
  asparagus_msgs::msg::HypothesisArray m;
  m.header(Header(a.trigger_stamp_ns, "rig"));
  m.calibration_version(a.calibration_version);
  m.camera_ids(a.camera_ids);
  for (const Hypothesis& h : a.hypotheses) m.hypotheses().push_back(ToMsg(h));
  m.ground_image_published(a.ground_image_published);
  return m;
}

HypothesisArray FromMsg(const asparagus_msgs::msg::HypothesisArray& m) {
  HypothesisArray a;
  a.trigger_stamp_ns = FromMsgTime(m.header().stamp());
  a.calibration_version = m.calibration_version();
  a.camera_ids = m.camera_ids();
  for (const auto& h : m.hypotheses()) a.hypotheses.push_back(FromMsg(h));
  a.ground_image_published = m.ground_image_published();
  return a;
}

asparagus_msgs::msg::HarvestTarget ToMsg(const HarvestTarget& t) {
  asparagus_msgs::msg::HarvestTarget m;
  m.header(Header(t.trigger_stamp_ns, "rig"));
  m.track_id(t.track_id);
  m.decision(static_cast<uint8_t>(t.decision));
  m.cut_point_rig(ToMsgPoint(t.cut_point_rig));
  m.cut_point_field(ToMsgPoint(t.cut_point_field));
  m.stem_length_m(t.stem_length_m);
  m.stem_length_sigma_m(t.stem_length_sigma_m);
  m.base_covariance(ToArray(t.base_covariance_m2));
  // 0 when there is no expected time (the message has no optional fields).
  m.expected_at_cutter(ToMsgTime(t.expected_at_cutter_ns.value_or(0)));
  m.uncertain(t.uncertain);
  m.reachable(t.reachable);
  return m;
}

HarvestTarget FromMsg(const asparagus_msgs::msg::HarvestTarget& m) {
  HarvestTarget t;
  t.trigger_stamp_ns = FromMsgTime(m.header().stamp());
  t.track_id = m.track_id();
  t.decision = static_cast<Decision>(m.decision());
  t.cut_point_rig = FromMsgPoint(m.cut_point_rig());
  t.cut_point_field = FromMsgPoint(m.cut_point_field());
  t.stem_length_m = m.stem_length_m();
  t.stem_length_sigma_m = m.stem_length_sigma_m();
  t.base_covariance_m2 = FromArray(m.base_covariance());
  const TimeNs at = FromMsgTime(m.expected_at_cutter());
  if (at != 0) t.expected_at_cutter_ns = at;
  t.uncertain = m.uncertain();
  t.reachable = m.reachable();
  return t;
}

asparagus_msgs::msg::TrackArray ToMsg(const TrackArray& a) {
  asparagus_msgs::msg::TrackArray m;
  m.header(Header(a.trigger_stamp_ns, "field"));
  m.T_field_rig(ToMsgPose(a.T_field_rig));
  for (const Track& t : a.tracks) m.tracks().push_back(ToMsg(t));
  return m;
}

TrackArray FromMsg(const asparagus_msgs::msg::TrackArray& m) {
  TrackArray a;
  a.trigger_stamp_ns = FromMsgTime(m.header().stamp());
  a.T_field_rig = FromMsgPose(m.T_field_rig());
  for (const auto& t : m.tracks()) a.tracks.push_back(FromMsg(t));
  return a;
}

geometry_msgs::msg::TwistWithCovarianceStamped ToMsg(const Odometry& o) {
  geometry_msgs::msg::TwistWithCovarianceStamped m;
  m.header(Header(o.stamp_ns, "rig"));
  m.twist().twist().linear().x(o.velocity_rig_m_s.x());
  m.twist().twist().linear().y(o.velocity_rig_m_s.y());
  m.twist().twist().angular().z(o.yaw_rate_rad_s);
  std::array<double, 36>& c = m.twist().covariance();
  c[0] = o.velocity_covariance_m2_s2(0, 0);
  c[1] = o.velocity_covariance_m2_s2(0, 1);
  c[6] = o.velocity_covariance_m2_s2(1, 0);
  c[7] = o.velocity_covariance_m2_s2(1, 1);
  c[35] = o.yaw_rate_variance_rad2_s2;
  // Linear z and the rates about x and y are not measured: a variance no filter trusts (ROS's
  // convention for an unmeasured axis).
  c[14] = c[21] = c[28] = kUnmeasuredVariance;
  return m;
}

Odometry FromMsg(const geometry_msgs::msg::TwistWithCovarianceStamped& m) {
  Odometry o;
  o.stamp_ns = FromMsgTime(m.header().stamp());
  o.velocity_rig_m_s = {m.twist().twist().linear().x(), m.twist().twist().linear().y()};
  const std::array<double, 36>& c = m.twist().covariance();
  o.velocity_covariance_m2_s2 << c[0], c[1], c[6], c[7];
  o.yaw_rate_rad_s = m.twist().twist().angular().z();
  o.yaw_rate_variance_rad2_s2 = c[35];
  return o;
}

void ToMsg(const GroundImage& g, sensor_msgs::msg::Image* out) {
  const cv::Mat& image = g.image;
  if (image.type() != CV_8UC1) throw std::invalid_argument("ToMsg: a ground image must be CV_8UC1");
  sensor_msgs::msg::Image& m = *out;
  m.header(Header(g.trigger_stamp_ns, "rig"));
  m.height(static_cast<uint32_t>(image.rows));
  m.width(static_cast<uint32_t>(image.cols));
  m.encoding("mono8");
  m.is_bigendian(0);
  m.step(static_cast<uint32_t>(image.cols));
  // resize keeps the capacity: no 0.8 MB allocation and zero-fill per image once sized.
  m.data().resize(image.total());
  for (int r = 0; r < image.rows; ++r) std::memcpy(m.data().data() + r * image.cols, image.ptr(r), image.cols);
}

std::optional<GroundImage> FromMsg(const sensor_msgs::msg::Image& m, const GroundGrid& region) {
  if (m.encoding() != "mono8" || m.width() != static_cast<uint32_t>(region.width_px) ||
      m.height() != static_cast<uint32_t>(region.height_px) || m.step() != m.width() ||
      m.data().size() != static_cast<size_t>(m.step()) * m.height()) {
    return std::nullopt;
  }
  GroundImage g;
  g.trigger_stamp_ns = FromMsgTime(m.header().stamp());
  g.grid = region;
  g.image = cv::Mat(static_cast<int>(m.height()), static_cast<int>(m.width()), CV_8UC1,
                    const_cast<uint8_t*>(m.data().data()))
                .clone();
  return g;
}

asparagus_msgs::msg::RigCalibration ToMsg(const RigCalibration& c) {
  asparagus_msgs::msg::RigCalibration m;
  m.header(Header(c.stamp_ns, "rig"));
  m.version(c.version);
  m.apply_from(ToMsgTime(c.apply_from_ns));
  for (const CameraCalibration& camera : c.cameras) m.cameras().push_back(ToMsg(camera));
  m.ground_plane().frame_id("rig");
  m.ground_plane().a(c.ground_plane_rig.a);
  m.ground_plane().b(c.ground_plane_rig.b);
  m.ground_plane().c(c.ground_plane_rig.c_m);
  m.ground_plane().residual_rms_m(c.ground_plane_rig.residual_rms_m);
  m.ground_plane().points_used(c.ground_plane_rig.points_used);
  m.reprojection_rms_px(c.reprojection_rms_px);
  return m;
}

RigCalibration FromMsg(const asparagus_msgs::msg::RigCalibration& m) {
  RigCalibration c;
  c.version = m.version();
  c.stamp_ns = FromMsgTime(m.header().stamp());
  c.apply_from_ns = FromMsgTime(m.apply_from());
  c.cameras.reserve(m.cameras().size());
  for (const auto& camera : m.cameras()) c.cameras.push_back(FromMsg(camera, m.version()));
  c.ground_plane_rig = {m.ground_plane().a(), m.ground_plane().b(), m.ground_plane().c(),
                        m.ground_plane().residual_rms_m(), m.ground_plane().points_used()};
  c.reprojection_rms_px = m.reprojection_rms_px();
  return c;
}

}  // namespace asparagus

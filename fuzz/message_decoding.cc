#include "fuzz/message_decoding.h"

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "calib_node/feature_check.h"
#include "common/config.h"
#include "common/contract_msgs.h"
#include "common/dds.h"
#include "common/feature_msgs.h"
#include "common/msg_conversions.h"
#include "common/progress.h"
#include "common/rig.h"
#include "common/topics.h"
#include "fusion_node/fusion_node_config.pb.h"
#include "fusion_node/hypotheses.h"
#include "fusion_node/tile_sync.h"
#include "fuzz/fuzz_support.h"
#include "tracker_node/tracker.h"
#include "tracker_node/tracker_node_config.pb.h"

namespace asparagus::fuzz {
namespace {

// The shipped configuration the nodes run with.
struct Shipped {
  config::Rig rig = LoadRig(ASPARAGUS_SOURCE_DIR "/deploy/config/rig.pbtxt");
  config::FusionNodeConfig fusion = LoadConfig<config::FusionNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/fusion_node.pbtxt");
  config::TrackerNodeConfig tracker =
      LoadConfig<config::TrackerNodeConfig>(ASPARAGUS_SOURCE_DIR "/deploy/config/tracker_node.pbtxt");
  calib::RigCameras cameras = calib::CamerasOf(rig);
};

const Shipped& Config() {
  static const Shipped shipped;
  return shipped;
}

fusion::TileSynchroniser Synchroniser() {
  return fusion::TileSynchroniser(fusion::ToSyncOptions(config::FusionNodeConfig(), Config().rig));
}

// fusion_node: the synchroniser's checks, then the hypotheses of the (degraded) instant.
void Handle(const asparagus_msgs::msg::GroundTile& m) {
  fusion::TileSynchroniser sync = Synchroniser();
  std::vector<fusion::Instant> ready = sync.Add(FromMsg(m), 0);
  for (fusion::Instant& i : sync.Poll(std::numeric_limits<TimeNs>::max())) ready.push_back(std::move(i));
  fusion::HypothesisFinder finder(fusion::ToHypothesisOptions(Config().fusion.hypotheses()),
                                  ToGroundGrid(Config().rig.ground_region()));
  for (const fusion::Instant& i : ready) finder.Find(i);
}

void Handle(const asparagus_msgs::msg::Trigger& m) {
  fusion::TileSynchroniser sync = Synchroniser();
  sync.Expect(FromMsgTime(m.header().stamp()), m.camera_ids());
}

// tracker_node: two steps on the hypotheses (a birth, then an association).
void Handle(const asparagus_msgs::msg::HypothesisArray& m) {
  const HypothesisArray a = FromMsg(m);
  tracker::Tracker tracker(tracker::ToTrackerOptions(Config().tracker, Config().rig));
  tracker::StepInput input{a.trigger_stamp_ns, a.hypotheses, std::nullopt, std::nullopt};
  tracker.Step(input);
  constexpr TimeNs kPeriod = 36'000'000;
  if (input.stamp > std::numeric_limits<TimeNs>::max() - kPeriod) return;
  input.stamp += kPeriod;
  tracker.Step(input);
}

void Handle(const asparagus_msgs::msg::HarvestTarget& m) { ToMsg(FromMsg(m)); }
void Handle(const asparagus_msgs::msg::TrackArray& m) { ToMsg(FromMsg(m)); }
void Handle(const asparagus_msgs::msg::Progress& m) { dds::FromMsg(m); }

// camera_node and fusion_node: every camera's model and pose.
void Handle(const asparagus_msgs::msg::RigCalibration& m) { FromMsg(m); }

// tracker_node's odometry and ground image: the converter alone.
void Handle(const geometry_msgs::msg::TwistWithCovarianceStamped& m) { FromMsg(m); }
void Handle(const sensor_msgs::msg::Image& m) { FromMsg(m, ToGroundGrid(Config().rig.ground_region())); }

// calib_node: the encoding's checks before the bytes are read, then the features'.
void Handle(const asparagus_msgs::msg::CalibFeatures& m) {
  const calib::DescriptorEncoding encoding{m.descriptor_type(), m.descriptor_bytes(), m.keypoints().size(),
                                           m.descriptors().size()};
  if (!calib::CheckEncoding(m.camera_id(), encoding, Config().cameras).empty()) return;
  calib::CheckFeatures(FromMsg(m), Config().cameras);
}

// Topics whose converter lives in an executable (diagnostics: the monitor): the decoding alone.
template <class Message>
void Handle(const Message&) {}

template <class PubSubType>
bool Decode(const uint8_t* bytes, size_t size, typename PubSubType::type* out) {
  if (size == 0 || size > std::numeric_limits<uint32_t>::max()) return false;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  std::memcpy(payload.data, bytes, size);
  payload.length = static_cast<uint32_t>(size);
  dds::CheckedPubSubType<PubSubType> type;  // as dds::Reader decodes
  return type.deserialize(&payload, out);
}

template <class Topic>
void Receive(const uint8_t* bytes, size_t size) {
  typename Topic::PubSubType::type message;
  if (!Decode<typename Topic::PubSubType>(bytes, size, &message)) return Refused("does not decode");
  try {
    Handle(message);
  } catch (const std::invalid_argument& e) {
    Refused(e);
  }
}

struct TopicEntry {
  const char* name;
  void (*receive)(const uint8_t*, size_t);
};

#define ASPARAGUS_TOPIC_ENTRY(Id, Type, name, profile) {name, &Receive<topics::Id>},
const TopicEntry kTopics[] = {ASPARAGUS_TOPICS(ASPARAGUS_TOPIC_ENTRY)};
#undef ASPARAGUS_TOPIC_ENTRY

}  // namespace

int TopicCount() { return static_cast<int>(sizeof kTopics / sizeof kTopics[0]); }
const char* TopicName(int topic) { return kTopics[topic % TopicCount()].name; }
int TopicIndex(const char* name) {
  for (int i = 0; i < TopicCount(); ++i) {
    if (std::strcmp(kTopics[i].name, name) == 0) return i;
  }
  return -1;
}
void ReceiveSample(int topic, const uint8_t* bytes, size_t size) { kTopics[topic % TopicCount()].receive(bytes, size); }

}  // namespace asparagus::fuzz

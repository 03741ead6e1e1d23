// The one converter of each contract to and from its DDS message (idl/README.md): the node
// executables and tools convert with these, the libraries never see a message.
#pragma once

#include "asparagus_msgs/msg/GroundTile.h"
#include "asparagus_msgs/msg/HarvestTarget.h"
#include "asparagus_msgs/msg/HypothesisArray.h"
#include "asparagus_msgs/msg/TrackArray.h"
#include "common/ground_tile.h"
#include "common/harvest_target.h"
#include "common/hypothesis.h"
#include "common/track.h"

namespace asparagus {

asparagus_msgs::msg::GroundTile ToMsg(const GroundTile& tile);
// The same into *msg, reusing its buffers: the frame path's (no allocation once they are sized).
void ToMsg(const GroundTile& tile, asparagus_msgs::msg::GroundTile* msg);
// The tile's bytes are copied. Data whose length is not the region's comes out as a 1 x length
// image, which a reader's checks then refuse (fusion's TileSynchroniser: wrong size).
GroundTile FromMsg(const asparagus_msgs::msg::GroundTile& msg);

asparagus_msgs::msg::HypothesisArray ToMsg(const HypothesisArray& hypotheses);
HypothesisArray FromMsg(const asparagus_msgs::msg::HypothesisArray& msg);

asparagus_msgs::msg::HarvestTarget ToMsg(const HarvestTarget& target);
HarvestTarget FromMsg(const asparagus_msgs::msg::HarvestTarget& msg);

asparagus_msgs::msg::TrackArray ToMsg(const TrackArray& tracks);
TrackArray FromMsg(const asparagus_msgs::msg::TrackArray& msg);

}  // namespace asparagus

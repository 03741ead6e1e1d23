// Ground truth as the sim/sim.proto messages written to truth.pbtxt.
#pragma once

#include "sim/sequence.h"
#include "sim/sim.pb.h"

namespace asparagus::sim {

truth::Object ToProto(const Object& object);
truth::Frame ToProto(const FrameState& frame, const config::Rig& rig);
// Objects, frames and (for board sequences) the board of a simulation.
truth::Truth MakeTruth(const Simulation& sim);

}  // namespace asparagus::sim

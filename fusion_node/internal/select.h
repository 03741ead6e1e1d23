// Candidates from the crossings, and the greedy choice among them (HypothesisFinder's last
// stages).
#pragma once

#include <vector>

#include "fusion_node/fusion_types.h"
#include "fusion_node/internal/candidate.h"
#include "fusion_node/internal/crossings.h"

namespace asparagus::fusion::internal {

// Every set of arms that Evaluate accepts, best (lowest rank) first, ties in the order found:
// triangles (paper), one arm per camera, of which two pairs cross (or one pair lies on one line);
// pairs that cross, and each with a third camera's blob into which this spear's arm merged when
// that lies on the pair's crossing; each arm with its window line.
std::vector<Candidate> ListCandidates(const Scene& s, const Crossings& c);

// A rig of more than three cameras sees a spear in more arms than a triangle holds, and the rest
// made a second and third hypothesis of it. A triangle taken grows by each other camera's free
// arm (not `used`) whose line passes its base within max_line_chi2 and at its near end (OnArm),
// nearest line first, one per camera, while Evaluate still accepts the set and its lines still
// meet (not spread). With three cameras a triangle holds them all: nothing changes.
void GrowTriangle(const Scene& s, const std::vector<bool>& used, Candidate* c);

// Takes candidates in order while none of their own arms serves an earlier one (a split blob's
// two lines exclude the whole blob's line, not each other; a merged blob serves one spear as its
// merged line and one at its own near end), each triangle grown (GrowTriangle); returns those
// whose base lies inside `region`.
std::vector<Hypothesis> SelectHypotheses(const Scene& s, const GroundGrid& region, std::vector<Candidate> candidates);

}  // namespace asparagus::fusion::internal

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

// Takes candidates in order while none of their own arms serves an earlier one (a split blob's
// two lines exclude the whole blob's line, not each other; a merged blob serves one spear as its
// merged line and one at its own near end); returns those whose base lies inside `region`.
std::vector<Hypothesis> SelectHypotheses(const std::vector<Arm>& arms, const GroundGrid& region,
                                         std::vector<Candidate> candidates);

}  // namespace asparagus::fusion::internal

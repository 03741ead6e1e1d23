#include "fusion_node/internal/select.h"

#include <algorithm>
#include <utility>

#include "fusion_node/internal/lines.h"

namespace asparagus::fusion::internal {

namespace {

void AddTriangles(const Scene& s, const Crossings& c, std::vector<Candidate>* out) {
  const std::vector<Arm>& arms = s.arms;
  const int num_tiles = static_cast<int>(c.by_camera.size());
  for (int ci = 0; ci < num_tiles; ++ci) {
    for (int cj = ci + 1; cj < num_tiles; ++cj) {
      for (int ck = cj + 1; ck < num_tiles; ++ck) {
        for (int a : c.by_camera[ci]) {
          for (int b : c.by_camera[cj]) {
            const bool ab = c.Edge(a, b) >= 0;
            if (!ab && !Parallel(arms[a], arms[b], s.min_sin)) continue;
            for (int x : c.by_camera[ck]) {
              // Crossings where each arm can have its base; one pair may be two arms on one line
              // instead (cameras facing each other across the spear), which Evaluate places by
              // the third.
              const bool ac = c.Edge(a, x) >= 0, bc = c.Edge(b, x) >= 0;
              if (ab + ac + bc < 2 || (!ac && !Parallel(arms[a], arms[x], s.min_sin)) ||
                  (!bc && !Parallel(arms[b], arms[x], s.min_sin)))
                continue;
              Candidate cand;
              if (Evaluate(s, {{a, b, x}, false}, &cand)) out->push_back(std::move(cand));
            }
          }
        }
      }
    }
  }
}

// A camera missing, or an arm lost or merged in a clump; with a third camera's blob into which
// this spear's arm merged when one is on the pair's crossing.
void AddPairs(const Scene& s, const Crossings& c, std::vector<Candidate>* out) {
  const std::vector<Arm>& arms = s.arms;
  const int na = c.num_arms;
  for (int a = 0; a < na; ++a) {
    for (int b = a + 1; b < na; ++b) {
      const int e = c.Edge(a, b);
      if (e < 0) continue;
      Candidate cand;
      if (Evaluate(s, {{a, b}, false}, &cand)) out->push_back(std::move(cand));
      for (int x = 0; x < na; ++x) {
        if (arms[x].camera == arms[a].camera || arms[x].camera == arms[b].camera) continue;
        if (!arms[x].usable || c.Edge(a, x) >= 0 || c.Edge(b, x) >= 0) continue;
        if (!InsideArm(arms[x], c.points[e], s.o)) continue;
        Candidate merged;
        if (Evaluate(s, {{a, b, x}, true}, &merged)) out->push_back(std::move(merged));
      }
    }
  }
}

}  // namespace

std::vector<Candidate> ListCandidates(const Scene& s, const Crossings& c) {
  std::vector<Candidate> candidates;
  AddTriangles(s, c, &candidates);
  AddPairs(s, c, &candidates);
  for (const auto& [own, line] : c.windows) {
    Candidate cand;
    if (Evaluate(s, {{own, line}, false}, &cand)) candidates.push_back(std::move(cand));
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& x, const Candidate& y) { return x.rank < y.rank; });
  return candidates;
}

std::vector<Hypothesis> SelectHypotheses(const std::vector<Arm>& arms, const GroundGrid& region,
                                         std::vector<Candidate> candidates) {
  const int na = static_cast<int>(arms.size());
  std::vector<bool> used(na, false);
  std::vector<std::vector<int>> parts(na);
  for (int a = 0; a < na; ++a) {
    if (arms[a].split_from >= 0) parts[arms[a].split_from].push_back(a);
  }
  std::vector<bool> used_merged(na, false);
  std::vector<Hypothesis> chosen;
  for (Candidate& c : candidates) {
    const std::vector<int>& set = c.set.arms;
    const int k_own = c.set.own();
    if (std::any_of(set.begin(), set.begin() + k_own, [&](int a) { return used[a]; })) continue;
    if (c.set.merged && used_merged[set.back()]) continue;
    if (c.set.merged) used_merged[set.back()] = true;
    for (int i = 0; i < k_own; ++i) {
      const int a = set[i];
      used[a] = true;
      if (arms[a].split_from >= 0) used[arms[a].split_from] = true;
      for (int part : parts[a]) used[part] = true;
    }
    // A spear standing in the tiles' margin beyond the region keeps its arms from serving
    // another hypothesis; it is not reported, as spears are sought inside the region.
    if (!region.Contains(c.h.base_rig)) continue;
    chosen.push_back(std::move(c.h));
  }
  return chosen;
}

}  // namespace asparagus::fusion::internal

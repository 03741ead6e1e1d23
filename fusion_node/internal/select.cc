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

// Arms that serve a hypothesis: its own, the blobs they were split from and the lines split
// from them (a split blob's two lines exclude the whole blob's line, not each other).
void MarkUsed(const std::vector<Arm>& arms, const std::vector<std::vector<int>>& parts, const Candidate& c,
              std::vector<bool>* used) {
  for (int i = 0; i < c.set.own(); ++i) {
    const int a = c.set.arms[i];
    (*used)[a] = true;
    if (arms[a].split_from >= 0) (*used)[arms[a].split_from] = true;
    for (int part : parts[a]) (*used)[part] = true;
  }
}

}  // namespace

void GrowTriangle(const Scene& s, const std::vector<bool>& used, Candidate* c) {
  const std::vector<Arm>& arms = s.arms;
  if (c->set.merged || c->set.own() != 3) return;
  std::vector<bool> has_camera(s.instant.tiles.size(), false);
  for (int a : c->set.arms) has_camera[arms[a].camera] = true;
  // The free arms whose line passes the base within its variance there, nearest first.
  std::vector<std::pair<double, int>> order;
  for (int x = 0; x < static_cast<int>(arms.size()); ++x) {
    const Arm& a = arms[x];
    if (!a.usable || a.window || has_camera[a.camera] || used[x] || (a.split_from >= 0 && used[a.split_from])) continue;
    const double chi2 = LineChi2(a, c->h.base_rig, s.o);
    if (chi2 <= s.o.max_line_chi2() && OnArm(a, c->h.base_rig, s.o)) order.emplace_back(chi2, x);
  }
  std::sort(order.begin(), order.end());
  for (const auto& [chi2, x] : order) {
    if (has_camera[arms[x].camera]) continue;
    ArmSet set = c->set;
    set.arms.push_back(x);
    Candidate grown;
    if (!Evaluate(s, set, &grown) || grown.spread) continue;
    *c = std::move(grown);
    has_camera[arms[x].camera] = true;
  }
}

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

std::vector<Hypothesis> SelectHypotheses(const Scene& s, const GroundGrid& region, std::vector<Candidate> candidates) {
  const std::vector<Arm>& arms = s.arms;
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
    GrowTriangle(s, used, &c);
    MarkUsed(arms, parts, c, &used);
    // A spear standing in the tiles' margin beyond the region keeps its arms from serving
    // another hypothesis; it is not reported, as spears are sought inside the region.
    if (!region.Contains(c.h.base_rig)) continue;
    chosen.push_back(std::move(c.h));
  }
  return chosen;
}

}  // namespace asparagus::fusion::internal

#include "fusion_node/internal/crossings.h"

#include <algorithm>
#include <cmath>

#include "fusion_node/internal/lines.h"
#include "fusion_node/internal/window.h"

namespace asparagus::fusion::internal {

Crossings FindCrossings(const std::vector<Arm>& arms, int num_cameras, const config::FusionHypotheses& o) {
  Crossings c;
  const int na = static_cast<int>(arms.size());
  c.num_arms = na;
  c.by_camera.resize(num_cameras);
  for (int a = 0; a < na; ++a) {
    if (arms[a].usable) c.by_camera[arms[a].camera].push_back(a);
  }
  const double min_sin = std::sin(o.min_crossing_angle_rad());
  c.edge.assign(static_cast<size_t>(na) * na, -1);
  for (int ci = 0; ci < num_cameras; ++ci) {
    for (int cj = ci + 1; cj < num_cameras; ++cj) {
      for (int a : c.by_camera[ci]) {
        for (int b : c.by_camera[cj]) {
          Eigen::Vector2d x;
          if (!Intersect(arms[a], arms[b], min_sin, &x)) continue;
          if (!OnArm(arms[a], x, o) || !OnArm(arms[b], x, o)) continue;
          c.edge[a * na + b] = c.edge[b * na + a] = static_cast<int>(c.points.size());
          c.points.push_back(x);
        }
      }
    }
  }
  return c;
}

void AddWindowLines(const Instant& instant, const config::FusionHypotheses& o, std::vector<Arm>* arms,
                    Crossings* c) {
  const int num_tiles = static_cast<int>(instant.tiles.size());
  const int blobs = c->num_arms;
  for (int own = 0; own < blobs; ++own) {
    const Arm a = (*arms)[own];  // a copy: the window lines pushed below may move *arms
    if (!a.usable || a.split_from >= 0 || a.end_merged) continue;
    for (int j = 0; j < num_tiles; ++j) {
      const std::vector<int>& others = c->by_camera[j];
      if (j == a.camera || std::any_of(others.begin(), others.end(), [&](int b) { return c->Edge(own, b) >= 0; }))
        continue;
      Arm line;
      if (!WindowLine(instant.tiles[j], j, a, o, &line)) continue;
      c->windows.emplace_back(own, static_cast<int>(arms->size()));
      arms->push_back(line);
    }
  }
  if (c->windows.empty()) return;
  const int all = static_cast<int>(arms->size());
  std::vector<int> wider(static_cast<size_t>(all) * all, -1);
  for (int a = 0; a < blobs; ++a)
    std::copy(c->edge.begin() + a * blobs, c->edge.begin() + (a + 1) * blobs, wider.begin() + a * all);
  c->edge.swap(wider);
  c->num_arms = all;
}

}  // namespace asparagus::fusion::internal

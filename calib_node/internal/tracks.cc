#include "calib_node/internal/tracks.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "calib_node/internal/keypoints.h"
#include "calib_node/internal/matching.h"

namespace asparagus::calib::internal {

int Images::FirstWithFeatures() const {
  for (int t = 0; t < instants(); ++t) {
    for (const Image& im : at[static_cast<size_t>(t)]) {
      if (im.features) return t;
    }
  }
  return -1;
}

Images NormaliseImages(const RigCameras& cameras, const std::vector<InstantFeatures>& instants) {
  Images images;
  images.at.assign(instants.size(), std::vector<Image>(cameras.ids.size()));
  for (size_t t = 0; t < instants.size(); ++t) {
    for (const CameraFeatures& f : instants[t].cameras) {
      const int c = cameras.Index(f.camera_id);
      if (c < 0) continue;
      Image& im = images.at[t][static_cast<size_t>(c)];
      im.features = &f;
      im.n = Normalise(f, cameras.models[static_cast<size_t>(c)]);
      im.first_id = images.num_ids;
      images.num_ids += static_cast<int>(f.keypoints.size());
    }
  }
  return images;
}

Disjoint::Disjoint(int n) : parent_(static_cast<size_t>(n)) { std::iota(parent_.begin(), parent_.end(), 0); }

int Disjoint::Find(int x) {
  while (parent_[static_cast<size_t>(x)] != x) {
    parent_[static_cast<size_t>(x)] = parent_[static_cast<size_t>(parent_[static_cast<size_t>(x)])];
    x = parent_[static_cast<size_t>(x)];
  }
  return x;
}

void Disjoint::Join(int a, int b) { parent_[static_cast<size_t>(Find(a))] = Find(b); }

MatchGraph MatchAll(const Images& images, const std::vector<Pose3>& prior_T_rig_cam,
                    const std::vector<double>& focal_px, double window_px,
                    const config::CalibSolveOptions& options) {
  MatchGraph graph(images.num_ids);
  graph.shifts.resize(static_cast<size_t>(images.instants()));
  auto match = [&](int t1, int c1, int t2, int c2) {
    const Image& a = images.at[static_cast<size_t>(t1)][static_cast<size_t>(c1)];
    const Image& b = images.at[static_cast<size_t>(t2)][static_cast<size_t>(c2)];
    if (!a.features || !b.features) return;
    std::optional<Eigen::Vector2d> shift;
    const auto m = MatchImages({a.features, &a.n, prior_T_rig_cam[static_cast<size_t>(c1)]},
                               {b.features, &b.n, prior_T_rig_cam[static_cast<size_t>(c2)]}, t1 == t2,
                               0.5 * (focal_px[static_cast<size_t>(c1)] + focal_px[static_cast<size_t>(c2)]),
                               window_px, options, &shift);
    if (t1 != t2 && shift && m.size() >= options.min_pair_matches()) {
      graph.shifts[static_cast<size_t>(t1)].push_back(*shift);
    }
    for (const auto& [i, j] : m) graph.sets.Join(a.first_id + i, b.first_id + j);
  };
  // The order of the joins decides the tracks' roots, hence their order: keep it.
  for (int t = 0; t < images.instants(); ++t) {
    for (int c1 = 0; c1 < images.cameras(); ++c1) {
      for (int c2 = c1 + 1; c2 < images.cameras(); ++c2) match(t, c1, t, c2);
      if (t + 1 < images.instants()) match(t, c1, t + 1, c1);
    }
  }
  return graph;
}

std::vector<Track> BuildTracks(const Images& images, Disjoint& sets) {
  std::map<int, std::vector<Observation>> by_root;
  std::map<int, bool> conflict;
  std::map<int, std::vector<int>> seen_images;
  const int num_cameras = images.cameras();
  for (int t = 0; t < images.instants(); ++t) {
    for (int c = 0; c < num_cameras; ++c) {
      const Image& im = images.at[static_cast<size_t>(t)][static_cast<size_t>(c)];
      for (size_t k = 0; k < im.n.size(); ++k) {
        const int root = sets.Find(im.first_id + static_cast<int>(k));
        auto& images_seen = seen_images[root];
        const int image_key = t * num_cameras + c;
        if (std::find(images_seen.begin(), images_seen.end(), image_key) != images_seen.end()) {
          conflict[root] = true;
        }
        images_seen.push_back(image_key);
        by_root[root].push_back({t, c, im.n[k], true});
      }
    }
  }
  std::vector<Track> tracks;
  for (auto& [root, obs] : by_root) {
    if (obs.size() < 2 || conflict.count(root)) continue;
    Track track;
    track.obs = std::move(obs);
    tracks.push_back(std::move(track));
  }
  return tracks;
}

}  // namespace asparagus::calib::internal

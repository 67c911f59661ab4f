// Union-find tracks.
#include "handrig/sfm/tracks.h"

#include <algorithm>
#include <numeric>

namespace handrig {

namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  size_t Find(size_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void Union(size_t a, size_t b) {
    a = Find(a), b = Find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<size_t> parent_;
};

}  // namespace

std::vector<Track> BuildTracks(const ViewGraph& graph, const std::map<uint32_t, DbImage>& images,
                               double max_duplicate_px, TrackStats* stats) {
  // Node = (image, keypoint), numbered by a per-image offset.
  std::map<uint32_t, size_t> offset;
  size_t total = 0;
  std::vector<uint32_t> image_of;
  for (const auto& [id, image] : images) {
    offset[id] = total;
    total += image.keypoints.size();
    image_of.insert(image_of.end(), image.keypoints.size(), id);
  }
  UnionFind sets(total);
  std::vector<char> used(total, 0);
  for (const ImagePair& p : graph.pairs) {
    if (!p.valid) continue;
    const size_t o1 = offset.at(p.image_id1), o2 = offset.at(p.image_id2);
    for (const auto& [k1, k2] : p.inliers) {
      sets.Union(o1 + k1, o2 + k2);
      used[o1 + k1] = used[o2 + k2] = 1;
    }
  }
  std::map<size_t, Track> by_root;
  for (size_t node = 0; node < total; ++node)
    if (used[node])
      by_root[sets.Find(node)].push_back(
          {image_of[node], static_cast<uint32_t>(node - offset.at(image_of[node]))});
  std::vector<Track> tracks;
  TrackStats s;
  for (auto& [root, track] : by_root) {
    // Nodes come in order of node number, i.e. sorted by image id then keypoint.
    Track unique;
    bool consistent = true;
    for (const TrackObservation& o : track) {
      if (!unique.empty() && unique.back().image_id == o.image_id) {
        const auto& kp = images.at(o.image_id).keypoints;
        if ((kp[o.keypoint] - kp[unique.back().keypoint]).norm() > max_duplicate_px)
          consistent = false;
        continue;
      }
      unique.push_back(o);
    }
    if (!consistent) {
      ++s.dropped_inconsistent;
      continue;
    }
    if (unique.size() >= 2) tracks.push_back(std::move(unique));
  }
  s.kept = static_cast<int>(tracks.size());
  if (stats) *stats = s;
  return tracks;
}

}  // namespace handrig

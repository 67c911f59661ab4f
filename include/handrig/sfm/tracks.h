#pragma once
// Feature tracks: union-find over the inlier matches of the valid view-graph pairs. A track that
// meets one image in two keypoints more than max_duplicate_px apart is inconsistent (two scene
// points were chained together) and is dropped; duplicates closer than that (SIFT keeps several
// orientations of one blob) are merged into the first keypoint.
#include <cstdint>
#include <map>
#include <vector>

#include "handrig/sfm/view_graph.h"

namespace handrig {

struct TrackObservation {
  uint32_t image_id = 0;
  uint32_t keypoint = 0;  // index into that image's keypoints
};

using Track = std::vector<TrackObservation>;  // one observation per image, sorted by image id

struct TrackStats {
  int kept = 0;
  int dropped_inconsistent = 0;
};

std::vector<Track> BuildTracks(const ViewGraph& graph, const std::map<uint32_t, DbImage>& images,
                               double max_duplicate_px, TrackStats* stats = nullptr);

}  // namespace handrig

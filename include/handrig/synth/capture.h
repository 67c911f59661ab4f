#pragma once
// `handrig synth OUT`: a synthetic phone capture of a hand with ground truth.
//
// OUT/images/view_NNN.jpg   JPEG photos (EXIF Make "handrig", Model "synthphone", FocalLength,
//                           FocalLengthIn35mmFilm); about rotated_fraction of them are stored
//                           rotated 90 degrees counter-clockwise with EXIF Orientation 6, so
//                           that viewers (and ingest) must rotate them clockwise for display.
// OUT/gt/                   cameras.txt, images.txt, points3D.txt (COLMAP text, display
//                           orientation, one shared camera), hand_mesh.ply, joints.json,
//                           depth/view_NNN.bin, masks/view_NNN.png and README.txt.
// Frames: see synth/hand_model.h (world: metres, z up, table top z = 0, fingers along +y).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/geometry/camera.h"
#include "handrig/io/colmap_model.h"
#include "handrig/synth/hand_model.h"

namespace handrig {

struct SynthOptions {
  int views = 40;                        // number of photos
  int width = 1600, height = 1200;       // image size in display orientation, px
  HandPose pose = HandPose::kSpread;     // hand pose
  int seed = 1;                          // drives skin tone, textures, light, cameras, rotations
  Handedness hand = Handedness::kRight;  // which hand
  double hand_scale = 1.0;               // size relative to a 185 mm adult hand
  double radial_distortion = 0.0;        // SIMPLE_RADIAL k of the lens (0: none)
  double rotated_fraction = 0.25;        // share of photos stored with EXIF orientation 6
  double no_hand_fraction = 0;           // share of photos panned away: no hand in frame
  bool second_hand =
      false;  // the other hand, flat, on the table 0.42 m (x scale) to the thumb side
  // false: the scene without the hand (table, newspaper, room; the cameras aim where it would be),
  // photos of something that is not a hand for the bad-input tests; gt/ then has no hand mesh
  // and no joints, and every mask is empty.
  bool hand_in_scene = true;
  int antialias = 2;                               // samples per pixel and axis
  bool shadows = true;                             // soft shadows of the key light
  double sensor_noise = 1.2;                       // noise standard deviation, 8-bit levels
  double focal_35mm = 26;                          // 35 mm equivalent focal length (EXIF), mm
  double focal_length_mm = 4.3;                    // true focal length written to EXIF, mm
  double min_distance = 0.35, max_distance = 0.5;  // camera to hand centre, m
  int rings = 3;               // camera rings (2 or 3: elevations 30/50/70 degrees)
  int jpeg_quality = 92;       // 1..100
  double mesh_voxel_mm = 0.7;  // marching-cubes voxel of the hand mesh, mm
  bool write_depth = true;     // write gt/depth/*.bin (float32, large)

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

// One photo of the capture. cam_from_world is in display orientation.
struct SynthView {
  std::string name;  // "view_000.jpg"
  Rigid3d cam_from_world;
  bool stored_rotated = false;  // stored rotated 90 degrees counter-clockwise, EXIF orientation 6
  bool hand_in_frame = true;    // false: panned away from the hand (no_hand_fraction)
};

struct SynthRig {
  Camera camera;  // id 1, SIMPLE_RADIAL (f, cx, cy, k), display orientation
  std::vector<SynthView> views;
};

// Focal length in pixels of a 35 mm equivalent focal length: f35 * diagonal_px / 43.27 mm.
double FocalPixelsFrom35mm(double focal_35mm, int width, int height);

// Cameras on rings around `target` like a person walking a phone around the hand: ring
// elevations 30/50/70 degrees (2 rings: 35/60), views shared in proportion to the ring's
// circumference, azimuth/elevation/distance/aim/roll jittered by the seed. A no_hand_fraction of
// them (picked by the seed) are panned sideways about the camera's own y axis until a sphere of
// 0.14 m x hand_scale around `target` lies outside the field of view.
SynthRig PlaceCameras(const SynthOptions& options, const Eigen::Vector3d& target);

// The rig as a COLMAP model (no 3D points) and the joints as JSON (see gt/README.txt).
SparseModel RigToSparseModel(const SynthRig& rig);
nlohmann::json JointsToJson(const HandModel& hand);

struct SynthSummary {
  int views = 0;
  int rotated_views = 0;
  int width = 0, height = 0;
  double focal_px = 0;
  size_t hand_vertices = 0, hand_triangles = 0;
  double mean_hand_coverage = 0;   // mean fraction of mask pixels per view
  double min_hand_coverage = 0;    // over the views with the hand in frame
  int views_without_hand = 0;      // panned away (no_hand_fraction)
  int views_with_second_hand = 0;  // with part of the second hand in frame (second_hand)
  double mesh_seconds = 0, render_seconds = 0, total_seconds = 0;
};

// Renders the capture into out_dir (created; must not already contain images/ or gt/: throws
// InputError). Throws InputError for bad options.
SynthSummary GenerateCapture(const SynthOptions& options, const std::filesystem::path& out_dir);

}  // namespace handrig

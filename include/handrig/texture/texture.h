#pragma once
// The texture stage: a seamless colour atlas for the hand mesh from the undistorted photos.
//
// Use (the stage wrapper pipeline/stage_texture.cpp does the file I/O):
//
//   TextureOptions options = ...;  options.Check();
//   TriangleMesh mesh = ReadPlyMesh(WS / "mesh/hand.ply");
//   std::vector<TextureView> views = ...;  // dense/sparse cameras + poses, dense/images photos,
//                                          // segment/masks (views held out by holdout_every
//                                          // left out: IsHeldOutView)
//   TextureResult r = BuildTexture(mesh, views, options);
//   cv::imwrite(tmp / "texture/atlas.png", r.atlas);
//   WriteFileAtomic(tmp / "texture/uv.bin", SerializeCornerUvs(r.corner_uvs));
//
// Frames and units: mesh vertices and camera poses share one world frame and unit (the SfM frame
// of dense/sparse); poses are cam_from_world (geometry/camera.h), pixel centres at +0.5.
// Images are CV_8UC3 BGR of the camera's size; masks CV_8UC1 of the same size (non-zero = hand)
// or empty (every pixel may texture the hand).
//
// Algorithm (after Waechter, Moehrle, Goesele 2014, "Let there be color!", as in mvs-texturing):
//  1. Candidate views per face: the face is in front of the camera, all three corners project
//     inside the image, the view direction is within max_view_angle_deg of the face normal
//     (either side: an inward-oriented mesh still textures, with a warning), the
//     centroid falls in the (dilated) hand mask, and the centroid and the three corners (pulled
//     10 % toward the centroid) are not occluded (embree shadow rays against the mesh itself).
//  2. Data term: the gradient magnitude integral over the face's projection (Sobel on grey, plus 1
//     grey level per pixel so that the projected area decides where the skin has no texture):
//     large for close, frontal, sharp views.
//  2b. Silhouette: a candidate whose face projects within silhouette_margin_faces of its projected
//     edge length of the (undilated) hand mask's border is dropped when the face has a candidate
//     that sees it farther inside the mask.
//  3. Photo-consistency: with >= 3 candidates, a view whose mean colour over the face is farther
//     than max(outlier_min_distance, outlier_mad_factor * MAD) from the per-channel median is
//     dropped (shadows, highlights, an occluder the mesh does not know of).
//  4. Labelling: Potts smoothness (smoothness per mean-length mesh edge whose faces take different
//     views, in units of the median face's best gradient integral; the data cost is the integral
//     a face loses against its best view), minimised by alpha-expansion (Boykov, Veksler, Zabih
//     2001: graph cuts over the faces that have the expanded view as a candidate) from the
//     best-quality labelling; then charts of fewer than min_chart_faces faces take, whole, the
//     view of the neighbouring chart they share the longest border with when it sees them all.
//  5. Segments: edge-connected faces with the same view; faces no view sees in edge-connected
//     groups whose normals are within 50 deg of their seed's. UV charts: segments, laid out by
//     projection into their view (or orthographically onto the plane normal to the seed's normal,
//     at half the seen texel density); small charts then join a neighbouring chart whose layout
//     carries them (in its image, facing the same way, not overlapping its faces, at >= 1/4 of
//     the projected area their own view gives them): their faces keep their colour source and
//     are resampled from it (barycentric), so UV charts are few and large. Each chart's
//     rectangle (plus padding_px of real image around it) is copied into a square power-of-two
//     atlas (shelf packing). The atlas is the smallest power of two that holds every chart at
//     the photo's resolution (texels_per_pixel), at most atlas_size; above that the charts are
//     scaled down uniformly.
//  6. Seam levelling (global, as mvs-texturing): an additive colour correction per (vertex,
//     segment), least squares on the colour differences of the segments meeting at each seam
//     vertex plus level_smoothness times the differences of neighbouring corrections inside a
//     segment; interpolated over each face in the atlas (barycentric). Off by default.
//     Local seam blend (seam_blend_rings): per vertex, the share of each view among the labels
//     of its faces, smoothed over the rings; a face near a seam blends the views it is a
//     candidate of by those weights (barycentric per texel), so colours change continuously
//     across a seam instead of jumping.
//  7. Faces that no view sees get vertex colours diffused (harmonic interpolation on the mesh
//     graph) from the levelled colours of the seen vertices (border vertices with outlier
//     colours - the table beside a slightly too large mesh - left out), interpolated over their
//     texels: never black. Texels around faces not textured by their chart's photo get their colours
//     (grown); unused atlas texels get the mean hand colour (mip-maps do not darken).
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/geometry/camera.h"
#include "handrig/io/ply.h"

namespace handrig {

struct TextureOptions {
  int atlas_size = 4096;              // largest atlas side, texels (a power of two)
  int holdout_every = 0;              // every k-th view (by name) is not used (eval); 0: none
  double texels_per_pixel = 1.0;      // texel density relative to the chosen photo's pixels
  double max_view_angle_deg = 75;     // views more oblique to a face are not candidates
  int mask_dilation_px = 2;           // the hand mask is grown by this before testing centroids
  // A face whose projection comes within this many of its own projected (longest) edge lengths
  // of the hand mask's border is textured from that view only when no view sees it farther
  // inside its mask: at the silhouette, any geometry error maps the background onto the skin.
  double silhouette_margin_faces = 2;  // 0: off
  double smoothness = 0.5;            // Potts cost per mean-length mesh edge between two views
  double seam_colour_weight = 0;      // seam cost grows by this per grey level the views differ
  int expansion_cycles = 5;           // alpha-expansion cycles (stops earlier at convergence)
  int min_chart_faces = 50;           // smaller charts move to a neighbour's view seeing them all
  double outlier_min_distance = 0.1;  // colour distance (RGB, 0..1) never called an outlier
  double outlier_mad_factor = 3;      // outliers: farther than this many MADs from the median
  int seam_blend_rings = 2;           // views blend across seams over this many vertex rings
  int padding_px = 3;                 // real image pixels kept around each chart, px
  // Global seam levelling (step 6). Off by default: on samples/hand24 (one exposure for all
  // photos) it lowers the re-rendering PSNR from 23.4 to 19.5 dB, because the seam differences
  // there come from geometry error, not exposure. On for photos of varying exposure.
  bool level_seams = false;
  double level_smoothness = 0.1;  // weight of the in-chart smoothness of the corrections

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming the bad option
};

// One photo that may texture the mesh.
struct TextureView {
  std::string name;
  Camera camera;  // any model of geometry/camera.h (undistorted PINHOLE in the workspace)
  Rigid3d cam_from_world;
  cv::Mat image;  // CV_8UC3 BGR, camera.width x camera.height
  cv::Mat mask;   // CV_8UC1 same size, non-zero = hand; empty = no mask
};

struct TextureSummary {
  int num_faces = 0;
  int num_views = 0;
  int num_views_used = 0;  // views that texture at least one face
  int num_charts = 0;
  int num_unseen_charts = 0;       // of num_charts: charts of faces no view sees
  int num_unseen_faces = 0;        // coloured by diffusion
  int num_outlier_rejections = 0;  // (face, view) candidates dropped as photo-inconsistent
  int num_silhouette_drops = 0;    // (face, view) candidates dropped for a view seeing it inside
  int num_label_changes = 0;       // faces whose view the smoothness term changed
  double mean_candidates = 0;      // candidate views per face
  int atlas_size = 0;              // side, texels
  double texel_scale = 1;          // texels per photo pixel actually used
  double atlas_fill = 0;           // fraction of the atlas covered by charts
  double seam_rms_before = 0;      // RMS colour jump at seam vertices before levelling, 0..255
  double seam_rms_after = 0;       // ... and after
  double seconds = 0;
  std::vector<std::string> warnings;
};

struct TextureResult {
  cv::Mat atlas;  // CV_8UC3 BGR, atlas_size x atlas_size
  // 3 per face in face-corner order; glTF convention: (0, 0) top-left corner of the atlas, v
  // down, texel (c, r) covers [c, c+1) x [r, r+1) / atlas_size.
  std::vector<Eigen::Vector2f> corner_uvs;
  TextureSummary summary;
};

// Throws InputError when the mesh has no faces or no view is given, Error when no face is seen
// by any view (the cameras do not look at the mesh: wrong frame?). HR_CHECKs image/mask sizes.
TextureResult BuildTexture(const TriangleMesh& mesh, const std::vector<TextureView>& views,
                           const TextureOptions& options);

// True for the views that holdout_every leaves out: indices k-1, 2k-1, ... of the views sorted by
// name (k = holdout_every; none for k = 0).
bool IsHeldOutView(int index_in_name_order, int holdout_every);

// texture/uv.bin: little-endian; bytes "HRUV", uint32 version (1), uint64 num_faces, then
// num_faces * 3 corners * (float32 u, float32 v) in face-corner order (the convention of
// TextureResult::corner_uvs). HR_CHECKs corner_uvs.size() % 3 == 0.
std::string SerializeCornerUvs(const std::vector<Eigen::Vector2f>& corner_uvs);
// Throws Error when the bytes are not such a file (magic, version, size).
std::vector<Eigen::Vector2f> ParseCornerUvs(const std::string& bytes);

}  // namespace handrig

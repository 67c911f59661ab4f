#include "handrig/synth/capture.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/files.h"
#include "handrig/core/log.h"
#include "handrig/core/progress.h"
#include "handrig/io/depth_map.h"
#include "handrig/io/exif.h"
#include "handrig/io/image.h"
#include "handrig/synth/render.h"
#include "handrig/synth/scene.h"
#include "handrig/synth/textures.h"

namespace handrig {

namespace {

constexpr double kDegree = std::numbers::pi / 180;
constexpr double kFullFrameDiagonalMm = 43.27;

using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Uniform in [lo, hi) from a hash.
double Uniform(uint32_t h, double lo, double hi) { return lo + (hi - lo) * HashToUnit(h); }

std::vector<int> ViewsPerRing(int views, const std::vector<double>& elevations) {
  double total = 0;
  for (double e : elevations) total += std::cos(e * kDegree);
  std::vector<int> counts;
  int assigned = 0;
  for (size_t r = 0; r < elevations.size(); ++r) {
    const int n =
        r + 1 == elevations.size()
            ? views - assigned
            : static_cast<int>(std::lround(views * std::cos(elevations[r] * kDegree) / total));
    counts.push_back(n);
    assigned += n;
  }
  return counts;
}

// Picks round(fraction * n) views by the seed (and `salt`, so that different picks differ).
std::vector<bool> PickViews(int n, double fraction, uint32_t seed, uint32_t salt) {
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return HashInts(seed, a, salt) < HashInts(seed, b, salt); });
  std::vector<bool> rotated(n, false);
  const int count = static_cast<int>(std::lround(fraction * n));
  for (int i = 0; i < count; ++i) rotated[order[i]] = true;
  return rotated;
}

std::string ViewStem(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "view_%03d", index);
  return name;
}

}  // namespace

void SynthOptions::Describe(Fields& f) {
  f("views", views, "number of photos");
  f("width", width, "image width in display orientation, px");
  f("height", height, "image height in display orientation, px");
  f("pose", pose, "hand pose");
  f("seed", seed, "random seed (skin, textures, light, cameras, rotations)");
  f("hand", hand, "which hand");
  f("hand_scale", hand_scale, "hand size relative to a 185 mm adult hand");
  f("radial_distortion", radial_distortion, "SIMPLE_RADIAL k of the lens");
  f("rotated_fraction", rotated_fraction, "share of photos stored with EXIF orientation 6");
  f("no_hand_fraction", no_hand_fraction, "share of photos panned away: no hand in frame");
  f("second_hand", second_hand, "the other hand, flat, on the table beside the scanned one");
  f("hand_in_scene", hand_in_scene, "false: no hand at all (photos of something else)");
  f("antialias", antialias, "samples per pixel and axis");
  f("shadows", shadows, "soft key-light shadows");
  f("sensor_noise", sensor_noise, "standard deviation of the pixel noise, 8-bit levels");
  f("focal_35mm", focal_35mm, "35 mm equivalent focal length, mm");
  f("focal_length_mm", focal_length_mm, "true focal length written to EXIF, mm");
  f("min_distance", min_distance, "minimum camera distance to the hand centre, m");
  f("max_distance", max_distance, "maximum camera distance to the hand centre, m");
  f("rings", rings, "camera rings (2 or 3)");
  f("jpeg_quality", jpeg_quality, "JPEG quality 1..100");
  f("mesh_voxel_mm", mesh_voxel_mm, "marching-cubes voxel of the hand mesh, mm");
  f("write_depth", write_depth, "write ground-truth depth maps");
}

void SynthOptions::Check() const {
  Require(views >= 1 && views <= 2000, "views", "must be in [1, 2000]");
  Require(width >= 16 && width <= 8192 && height >= 16 && height <= 8192, "width/height",
          "must be in [16, 8192]");
  Require(hand_scale >= 0.3 && hand_scale <= 3, "hand_scale", "must be in [0.3, 3]");
  Require(std::abs(radial_distortion) <= 0.5, "radial_distortion", "must be in [-0.5, 0.5]");
  Require(rotated_fraction >= 0 && rotated_fraction <= 1, "rotated_fraction", "must be in [0, 1]");
  Require(no_hand_fraction >= 0 && no_hand_fraction <= 0.5, "no_hand_fraction",
          "must be in [0, 0.5]");
  Require(antialias >= 1 && antialias <= 8, "antialias", "must be in [1, 8]");
  Require(sensor_noise >= 0 && sensor_noise <= 20, "sensor_noise", "must be in [0, 20]");
  Require(focal_35mm >= 10 && focal_35mm <= 200, "focal_35mm", "must be in [10, 200]");
  Require(focal_length_mm > 0, "focal_length_mm", "must be positive");
  Require(min_distance >= 0.1 && max_distance >= min_distance && max_distance <= 5,
          "min_distance/max_distance", "need 0.1 <= min_distance <= max_distance <= 5");
  Require(rings == 2 || rings == 3, "rings", "must be 2 or 3");
  Require(jpeg_quality >= 1 && jpeg_quality <= 100, "jpeg_quality", "must be in [1, 100]");
  Require(mesh_voxel_mm >= 0.2 && mesh_voxel_mm <= 5, "mesh_voxel_mm", "must be in [0.2, 5]");
}

double FocalPixelsFrom35mm(double focal_35mm, int width, int height) {
  return focal_35mm * std::hypot(width, height) / kFullFrameDiagonalMm;
}

namespace {

// The camera turned about its own y axis (left or right by `side`) so far that a sphere of
// 0.14 m x hand_scale around the aim, `distance` away, leaves the horizontal field of view.
Rigid3d PanAwayFromHand(const Camera& camera, const Rigid3d& cam_from_world,
                        const Eigen::Vector3d& eye, double distance, const SynthOptions& options,
                        double side) {
  const double half_fov = std::atan(0.5 * camera.width / FocalLengthX(camera));
  const double radius = std::min(0.14 * options.hand_scale, 0.9 * distance);
  const double angle =
      (half_fov + std::asin(radius / distance) + 5 * kDegree) * (side < 0.5 ? -1 : 1);
  Rigid3d panned;
  panned.rotation = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()) * cam_from_world.rotation;
  panned.translation = -(panned.rotation * eye);
  return panned;
}

}  // namespace

SynthRig PlaceCameras(const SynthOptions& options, const Eigen::Vector3d& target) {
  SynthRig rig;
  rig.camera = MakeCamera(CameraModel::kSimpleRadial, options.width, options.height,
                          FocalPixelsFrom35mm(options.focal_35mm, options.width, options.height),
                          {0.5 * options.width, 0.5 * options.height}, {options.radial_distortion});
  rig.camera.id = 1;
  const std::vector<double> elevations =
      options.rings == 3 ? std::vector<double>{30, 50, 70} : std::vector<double>{35, 60};
  const std::vector<int> counts = ViewsPerRing(options.views, elevations);
  const uint32_t seed = HashInts(static_cast<uint32_t>(options.seed), 0xCA3E7A5u);
  const std::vector<bool> rotated = PickViews(options.views, options.rotated_fraction, seed, 7);
  const std::vector<bool> no_hand = PickViews(options.views, options.no_hand_fraction, seed, 11);
  int index = 0;
  for (size_t ring = 0; ring < counts.size(); ++ring) {
    const double start = Uniform(HashInts(seed, ring, 1), 0, 360);
    for (int k = 0; k < counts[ring]; ++k, ++index) {
      auto u = [&](uint32_t what, double lo, double hi) {
        return Uniform(HashInts(seed, index, what), lo, hi);
      };
      const double spacing = 360.0 / counts[ring];
      const double azimuth = (start + spacing * (k + u(2, -0.3, 0.3))) * kDegree;
      const double elevation = (elevations[ring] + u(3, -4, 4)) * kDegree;
      const double distance = u(4, options.min_distance, options.max_distance);
      const Eigen::Vector3d aim =
          target + Eigen::Vector3d(u(5, -0.015, 0.015), u(6, -0.015, 0.015), u(7, -0.005, 0.005));
      const Eigen::Vector3d eye =
          target + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth),
                                              std::sin(elevation));
      Rigid3d pose = LookAt(eye, aim, Eigen::Vector3d::UnitZ());
      const Eigen::Quaterniond roll(
          Eigen::AngleAxisd(u(8, -6, 6) * kDegree, Eigen::Vector3d::UnitZ()));
      pose.rotation = roll * pose.rotation;
      pose.translation = roll * pose.translation;
      if (no_hand[index])
        pose = PanAwayFromHand(rig.camera, pose, eye, distance, options, u(9, 0, 1));
      rig.views.push_back({ViewStem(index) + ".jpg", pose, rotated[index], !no_hand[index]});
    }
  }
  return rig;
}

SparseModel RigToSparseModel(const SynthRig& rig) {
  SparseModel model;
  model.cameras[rig.camera.id] = rig.camera;
  for (size_t i = 0; i < rig.views.size(); ++i) {
    Image image;
    image.id = static_cast<uint32_t>(i + 1);
    image.camera_id = rig.camera.id;
    image.name = rig.views[i].name;
    image.cam_from_world_rotation = rig.views[i].cam_from_world.rotation;
    image.cam_from_world_translation = rig.views[i].cam_from_world.translation;
    model.images[image.id] = image;
  }
  return model;
}

nlohmann::json JointsToJson(const HandModel& hand) {
  nlohmann::json joints = nlohmann::json::array();
  for (int i = 0; i < kNumHandJoints; ++i) {
    const Eigen::Vector3d& p = hand.joints[i];
    joints.push_back({{"index", i},
                      {"name", HandJointName(i)},
                      {"parent", ParentJoint(i)},
                      {"position", {p.x(), p.y(), p.z()}}});
  }
  return {{"hand", EnumToString(hand.side)},
          {"pose", EnumToString(hand.pose)},
          {"scale", hand.scale},
          {"units", "metres"},
          {"frame",
           "world: z up, table top is the plane z = 0, wrist joint above the origin, fingers along "
           "+y, palm facing -z; right hand thumb toward -x, left hand thumb toward +x"},
          {"tip_convention",
           "TIP joints lie on the distal segment's axis 1 mm (times scale) "
           "inside the end of the fingertip"},
          {"joints", joints}};
}

namespace {

const char* const kReadme =
    R"(Ground truth of a handrig synthetic capture (handrig synth).

World frame: metres, z up, the table top is the plane z = 0; the wrist joint is above the origin,
the fingers point along +y and the palm faces -z (down). Right hand: thumb toward -x; left: +x.
cameras.txt/images.txt/points3D.txt: COLMAP text model. Poses are cam_from_world (x right, y down,
  z forward), in DISPLAY orientation, i.e. for the images after applying their EXIF orientation
  (some photos are stored rotated 90 deg counter-clockwise with EXIF Orientation 6). One shared
  SIMPLE_RADIAL camera (f, cx, cy, k); pixel centres at +0.5 as in COLMAP. points3D.txt is empty.
hand_mesh.ply: the hand only (with a ~65 mm forearm stub hidden in the sleeve), world frame,
  metres, watertight, faces counter-clockwise seen from outside, per-vertex normals.
joints.json: 21 joints in MediaPipe order (index, name, parent, position in metres, world frame),
  hand side, pose, scale. Joints are bone-axis centres inside the surface; TIP joints are on the
  distal axis 1 mm (times scale) inside the fingertip's end.
depth/<view>.bin: COLMAP depth-map format (float32, "W&H&1&" header), z-depth in metres along the
  camera axis of the ray through each pixel centre, display orientation; every pixel hits something
  (hand, table, sleeve or room), so no depth is 0. (Absent when written with write_depth=false;
  `handrig synth` with the same options re-renders them exactly.)
masks/<view>.png: 8-bit, 255 where the pixel centre's first hit is the hand, else 0, display
  orientation.
)";

void WritePhoto(const std::filesystem::path& path, const cv::Mat& display, const SynthView& view,
                const SynthOptions& options) {
  cv::Mat stored = display;
  if (view.stored_rotated) cv::rotate(display, stored, cv::ROTATE_90_COUNTERCLOCKWISE);
  WriteJpeg(path, stored, options.jpeg_quality);
  ExifInfo exif;
  exif.make = "handrig";
  exif.model = "synthphone";
  exif.orientation = view.stored_rotated ? 6 : 1;
  exif.focal_length_mm = options.focal_length_mm;
  exif.focal_length_35mm = options.focal_35mm;
  exif.pixel_x_dimension = stored.cols;
  exif.pixel_y_dimension = stored.rows;
  WriteExif(path, exif);
}

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (!cv::imencode(".png", image, bytes)) throw Error("cannot encode " + path.string());
  WriteFileAtomic(path, std::string(bytes.begin(), bytes.end()));
}

// The other hand, flat, resting on the table 0.42 m (times the hand scale) to the thumb side of
// the scanned one (its thumb toward it), so that it enters the frame of some views.
HandModel OtherHand(const HandOptions& scanned) {
  HandOptions options = scanned;
  options.side = scanned.side == Handedness::kRight ? Handedness::kLeft : Handedness::kRight;
  options.pose = HandPose::kFlat;
  HandModel other = BuildHand(options);
  // A right hand's thumb points toward -x (synth/hand_model.h).
  const double dx = (scanned.side == Handedness::kRight ? -0.42 : 0.42) * scanned.scale;
  const Eigen::Vector3d shift(dx, 0, 0);
  for (Eigen::Vector3f& v : other.mesh.vertices) v += shift.cast<float>();
  for (Eigen::Vector3d& j : other.joints) j += shift;
  other.offset += shift;
  return other;
}

// Does any of (a subsample of) the second hand's vertices project into the view?
bool SecondHandInFrame(const SynthScene& scene, const Camera& camera, const Rigid3d& pose) {
  const std::optional<HandModel>& other = scene.other_hand();
  if (!other) return false;
  for (size_t i = 0; i < other->mesh.vertices.size(); i += 97) {
    Eigen::Vector2d pixel;
    if (ProjectWorldPoint(camera, pose, other->mesh.vertices[i].cast<double>(), &pixel) &&
        pixel.x() >= 0 && pixel.y() >= 0 && pixel.x() < camera.width && pixel.y() < camera.height)
      return true;
  }
  return false;
}

void PrepareOutput(const std::filesystem::path& out, bool with_depth) {
  for (const char* sub : {"images", "gt"})
    if (std::filesystem::exists(out / sub))
      throw InputError("output directory " + out.string() + " already has " + sub + "/",
                       "synth does not overwrite an existing capture",
                       "choose a new directory or delete the old capture");
  for (const char* sub : {"images", "gt/masks"}) std::filesystem::create_directories(out / sub);
  if (with_depth) std::filesystem::create_directories(out / "gt" / "depth");
}

}  // namespace

SynthSummary GenerateCapture(const SynthOptions& options, const std::filesystem::path& out_dir) {
  options.Check();
  const auto start = Clock::now();
  PrepareOutput(out_dir, options.write_depth);
  HandOptions hand_options;
  hand_options.pose = options.pose;
  hand_options.side = options.hand;
  hand_options.scale = options.hand_scale;
  hand_options.voxel_mm = options.mesh_voxel_mm;
  const SynthScene scene(
      BuildHand(hand_options), static_cast<uint32_t>(options.seed),
      options.second_hand ? std::optional<HandModel>(OtherHand(hand_options)) : std::nullopt,
      options.hand_in_scene);
  SynthSummary summary;
  summary.mesh_seconds = SecondsSince(start);
  summary.hand_vertices = scene.hand().mesh.vertices.size();
  summary.hand_triangles = scene.hand().mesh.faces.size();
  spdlog::info("synth: {} hand, pose {}, mesh {} triangles ({:.1f} s)", EnumToString(options.hand),
               EnumToString(options.pose), summary.hand_triangles, summary.mesh_seconds);

  const SynthRig rig = PlaceCameras(options, scene.HandCentre());
  RenderOptions render;
  render.antialias = options.antialias;
  render.shadows = options.shadows;
  render.sensor_noise = options.sensor_noise;
  const auto render_start = Clock::now();
  Progress progress("synth: rendering", options.views);
  summary.min_hand_coverage = 1;
  for (size_t i = 0; i < rig.views.size(); ++i) {
    const SynthView& view = rig.views[i];
    const uint32_t view_seed = HashInts(static_cast<uint32_t>(options.seed), i, 0x51E5u);
    const RenderedView rendered =
        RenderView(scene, rig.camera, view.cam_from_world, render, view_seed);
    const std::string stem = ViewStem(static_cast<int>(i));
    WritePhoto(out_dir / "images" / view.name, rendered.bgr, view, options);
    WritePng(out_dir / "gt" / "masks" / (stem + ".png"), rendered.mask);
    if (options.write_depth)
      WriteColmapMap(out_dir / "gt" / "depth" / (stem + ".bin"), rendered.depth);
    const double coverage = cv::countNonZero(rendered.mask) / double(rendered.mask.total());
    if (view.hand_in_frame && options.hand_in_scene) {
      summary.mean_hand_coverage += coverage;
      summary.min_hand_coverage = std::min(summary.min_hand_coverage, coverage);
    } else {
      ++summary.views_without_hand;
      HR_CHECK(coverage == 0, "a view without the hand still shows it");
    }
    summary.rotated_views += view.stored_rotated;
    summary.views_with_second_hand += SecondHandInFrame(scene, rig.camera, view.cam_from_world);
    progress.Tick();
  }
  summary.render_seconds = SecondsSince(render_start);
  const int hand_views = options.views - summary.views_without_hand;
  if (hand_views > 0) summary.mean_hand_coverage /= hand_views;

  const std::filesystem::path gt = out_dir / "gt";
  WriteSparseModelText(gt, RigToSparseModel(rig));
  if (options.hand_in_scene) {
    WritePlyMesh(gt / "hand_mesh.ply", scene.hand().mesh);
    WriteJson(gt / "joints.json", JointsToJson(scene.hand()));
  }
  WriteFileAtomic(gt / "README.txt", kReadme);
  summary.views = options.views;
  summary.width = options.width;
  summary.height = options.height;
  summary.focal_px = FocalLengthX(rig.camera);
  summary.total_seconds = SecondsSince(start);
  spdlog::info(
      "synth: {} views {}x{} in {:.1f} s (render {:.1f} s), hand covers {:.1f}% on average",
      summary.views, summary.width, summary.height, summary.total_seconds, summary.render_seconds,
      100 * summary.mean_hand_coverage);
  return summary;
}

}  // namespace handrig

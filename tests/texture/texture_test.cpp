// Texture tests against ground truth: a sphere with a known colour function on its surface is
// rendered into known cameras, textured back from those photos, and re-rendered.
#include "handrig/texture/texture.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <tuple>

#include "../../src/texture/internal.h"
#include "../eval/test_meshes.h"
#include "handrig/core/error.h"
#include "handrig/geometry/raycast.h"

namespace handrig {
namespace {

// The surface colour (BGR, 0..255) at a point: smooth stripes, never dark.
cv::Vec3b Pattern(const Eigen::Vector3f& p) {
  return cv::Vec3b(cv::saturate_cast<uint8_t>(128 + 50 * std::sin(6 * p.x() + 1)),
                   cv::saturate_cast<uint8_t>(128 + 50 * std::sin(5 * p.y() + 2 * p.z())),
                   cv::saturate_cast<uint8_t>(128 + 50 * std::sin(7 * p.z() + 0.5)));
}

const cv::Vec3b kBackground(40, 160, 60);

struct Shot {
  Camera camera;
  Rigid3d pose;
};

Shot ShotFrom(const Eigen::Vector3d& eye, int width = 320, int height = 240) {
  return {MakeCamera(CameraModel::kPinhole, width, height, 300, {width / 2.0, height / 2.0}),
          LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())};
}

// Calls fn(col, row, hit, world point) for the first hit of every pixel's centre ray.
template <class Fn>
void CastPixels(const RayCaster& caster, const Shot& shot, Fn&& fn) {
  const Eigen::Matrix3d r_wc = shot.pose.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3f centre = CameraCenter(shot.pose).cast<float>();
  for (int y = 0; y < shot.camera.height; ++y)
    for (int x = 0; x < shot.camera.width; ++x) {
      Ray ray;
      ray.origin = centre;
      ray.direction = (r_wc * CameraRayFromImage(shot.camera, {x + 0.5, y + 0.5})).cast<float>();
      const RayHit hit = caster.Intersect(ray);
      fn(x, y, hit, Eigen::Vector3f(centre + hit.distance * ray.direction));
    }
}

using PatternFn = cv::Vec3b (*)(const Eigen::Vector3f&);

TextureView Photograph(const TriangleMesh& mesh, const Shot& shot, const std::string& name,
                       PatternFn pattern = Pattern) {
  const RayCaster caster(mesh.vertices, mesh.faces);
  TextureView view{name, shot.camera, shot.pose,
                   cv::Mat(shot.camera.height, shot.camera.width, CV_8UC3, kBackground),
                   cv::Mat(shot.camera.height, shot.camera.width, CV_8UC1, cv::Scalar(0))};
  CastPixels(caster, shot, [&](int x, int y, const RayHit& hit, const Eigen::Vector3f& p) {
    if (!hit.hit()) return;
    view.image.at<cv::Vec3b>(y, x) = pattern(p);
    view.mask.at<uint8_t>(y, x) = 255;
  });
  return view;
}

// The textured mesh seen by `shot` (bilinear atlas lookup); `rendered` marks the mesh's pixels.
cv::Mat RenderTextured(const TriangleMesh& mesh, const TextureResult& tex, const Shot& shot,
                       cv::Mat* rendered) {
  const RayCaster caster(mesh.vertices, mesh.faces);
  cv::Mat image(shot.camera.height, shot.camera.width, CV_8UC3, kBackground);
  *rendered = cv::Mat(image.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat atlas_cv;
  CastPixels(caster, shot, [&](int x, int y, const RayHit& hit, const Eigen::Vector3f&) {
    if (!hit.hit()) return;
    const int f = static_cast<int>(hit.triangle);
    const Eigen::Vector2f uv =
        (1 - hit.barycentric.x() - hit.barycentric.y()) * tex.corner_uvs[3 * f] +
        hit.barycentric.x() * tex.corner_uvs[3 * f + 1] +
        hit.barycentric.y() * tex.corner_uvs[3 * f + 2];
    cv::Mat px;
    cv::getRectSubPix(tex.atlas, {1, 1},
                      {uv.x() * tex.atlas.cols - 0.5f, uv.y() * tex.atlas.rows - 0.5f}, px);
    image.at<cv::Vec3b>(y, x) = px.at<cv::Vec3b>(0, 0);
    rendered->at<uint8_t>(y, x) = 255;
  });
  return image;
}

double Psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  double sum = 0;
  long n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x)
      if (mask.at<uint8_t>(y, x)) {
        const cv::Vec3d d = cv::Vec3d(a.at<cv::Vec3b>(y, x)) - cv::Vec3d(b.at<cv::Vec3b>(y, x));
        sum += d.dot(d);
        n += 3;
      }
  return 10 * std::log10(255.0 * 255.0 / (sum / n));
}

// Interior pixels only: a pixel whose 3x3 neighbourhood is all mesh (silhouette pixels of a
// faceted sphere depend on sub-pixel geometry, not on the texture).
cv::Mat Interior(const cv::Mat& mask) {
  cv::Mat out;
  cv::erode(mask, out, cv::Mat::ones(3, 3, CV_8UC1));
  return out;
}

std::vector<Eigen::Vector3d> Ring(int n, double radius, double height, double phase = 0) {
  std::vector<Eigen::Vector3d> eyes;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + phase;
    eyes.emplace_back(radius * std::cos(a), radius * std::sin(a), height);
  }
  return eyes;
}

std::vector<TextureView> PhotographAll(const TriangleMesh& mesh,
                                       const std::vector<Eigen::Vector3d>& eyes,
                                       PatternFn pattern = Pattern) {
  std::vector<TextureView> views;
  for (size_t i = 0; i < eyes.size(); ++i)
    views.push_back(Photograph(mesh, ShotFrom(eyes[i]), "view_" + std::to_string(i), pattern));
  return views;
}

std::vector<Eigen::Vector3d> SurroundingEyes() {
  std::vector<Eigen::Vector3d> eyes = Ring(8, 4, 1.5);
  for (const auto& e : Ring(6, 4, -2, 0.4)) eyes.push_back(e);
  eyes.emplace_back(0.3, 0.2, 4.2);
  eyes.emplace_back(-0.2, 0.3, -4.2);
  return eyes;
}

TEST(BuildTexture, HeldOutViewIsReproduced) {
  const TriangleMesh sphere = testing::Icosphere(4);
  const std::vector<TextureView> views = PhotographAll(sphere, SurroundingEyes());
  const TextureResult tex = BuildTexture(sphere, views, {});
  ASSERT_EQ(tex.corner_uvs.size(), 3 * sphere.faces.size());
  EXPECT_EQ(tex.summary.num_unseen_faces, 0);
  EXPECT_EQ(tex.atlas.cols & (tex.atlas.cols - 1), 0);
  EXPECT_LE(tex.atlas.cols, 2048);  // automatic downscale from 4096: 16 views of 320x240 fit
  for (const Eigen::Vector2f& uv : tex.corner_uvs) {
    ASSERT_GE(uv.x(), 0);
    ASSERT_LE(uv.x(), 1);
  }
  // A camera between the photos' positions, closer: the texture must hold up.
  const Shot held_out = ShotFrom({2.2, 2.0, 0.4});
  const TextureView truth = Photograph(sphere, held_out, "truth");
  cv::Mat rendered;
  const cv::Mat image = RenderTextured(sphere, tex, held_out, &rendered);
  EXPECT_EQ(cv::countNonZero(rendered), cv::countNonZero(truth.mask));
  const double psnr = Psnr(image, truth.image, Interior(rendered));
  RecordProperty("held_out_psnr_db", std::to_string(psnr));
  EXPECT_GT(psnr, 45) << "measured 56.7 dB when written";
}

TEST(BuildTexture, FacesNoViewSeesAreColouredNotBlack) {
  const TriangleMesh sphere = testing::Icosphere(4);
  // Three cameras on the +x side only: the -x half of the sphere is unseen.
  const std::vector<TextureView> views =
      PhotographAll(sphere, {{4, 0, 0.5}, {3.5, 1.5, 0}, {3.5, -1.5, -0.5}});
  const TextureResult tex = BuildTexture(sphere, views, {});
  EXPECT_GT(tex.summary.num_unseen_faces, static_cast<int>(sphere.faces.size()) / 4);
  // Laid out in a few plane charts (normals within 50 deg of each seed's), not one per face.
  EXPECT_LE(tex.summary.num_unseen_charts, 12) << tex.summary.num_unseen_faces << " unseen faces";
  const Shot back = ShotFrom({-4, 0, 0});
  cv::Mat rendered;
  const cv::Mat image = RenderTextured(sphere, tex, back, &rendered);
  ASSERT_GT(cv::countNonZero(rendered), 1000);
  // Diffused colours lie within the range of the seen ones (the pattern is 78..178).
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (rendered.at<uint8_t>(y, x))
        for (int ch = 0; ch < 3; ++ch) {
          ASSERT_GE(image.at<cv::Vec3b>(y, x)[ch], 70) << x << "," << y;
          ASSERT_LE(image.at<cv::Vec3b>(y, x)[ch], 186) << x << "," << y;
        }
}

TEST(BuildTexture, ExposureDifferencesAreLevelled) {
  const TriangleMesh sphere = testing::Icosphere(4);
  std::vector<TextureView> views = PhotographAll(sphere, SurroundingEyes());
  for (size_t i = 0; i < views.size(); i += 2)
    views[i].image.convertTo(views[i].image, -1, 0.75, 0);
  TextureOptions off;
  off.level_seams = false;
  const TextureResult raw = BuildTexture(sphere, views, off);
  TextureOptions on;
  on.level_seams = true;
  const TextureResult levelled = BuildTexture(sphere, views, on);
  EXPECT_GT(raw.summary.seam_rms_before, 10);
  EXPECT_DOUBLE_EQ(raw.summary.seam_rms_after, raw.summary.seam_rms_before);
  EXPECT_LT(levelled.summary.seam_rms_after, 0.25 * levelled.summary.seam_rms_before);
  // Rendered: the levelled texture differs from the truth by a smooth exposure, not by patches:
  // its error after removing the mean offset is much smaller than the raw one's.
  const Shot shot = ShotFrom({2.2, 2.0, 0.4});
  const TextureView truth = Photograph(sphere, shot, "truth");
  auto detrended_rms = [&](const TextureResult& tex) {
    cv::Mat rendered;
    const cv::Mat image = RenderTextured(sphere, tex, shot, &rendered);
    const cv::Mat interior = Interior(rendered);
    cv::Mat ratio;  // per-pixel brightness ratio, so that a global gain is not penalised
    cv::Mat a, b;
    image.convertTo(a, CV_32FC3);
    truth.image.convertTo(b, CV_32FC3);
    cv::divide(a, b + cv::Scalar::all(1), ratio);
    cv::Scalar mean, stddev;
    cv::meanStdDev(ratio, mean, stddev, interior);
    return (stddev[0] + stddev[1] + stddev[2]) / 3;
  };
  const double raw_spread = detrended_rms(raw), levelled_spread = detrended_rms(levelled);
  RecordProperty("gain_spread",
                 std::to_string(raw_spread) + " -> " + std::to_string(levelled_spread));
  EXPECT_LT(levelled_spread, 0.6 * raw_spread) << raw_spread << " -> " << levelled_spread;
}

// A reconstruction 4 % too large: near each photo's silhouette its faces project onto the table.
// Textured from the views that see them inside the hand, the table does not show on the skin and
// the views agree along the seams.
TEST(BuildTexture, TooLargeMeshTakesNoTableFromTheSilhouette) {
  const TriangleMesh sphere = testing::Icosphere(4);
  TriangleMesh inflated = sphere;
  for (Eigen::Vector3f& v : inflated.vertices) v *= 1.04f;
  std::vector<TextureView> views = PhotographAll(sphere, SurroundingEyes());
  for (TextureView& view : views)  // a newspaper-like table: its edges attract the data term
    for (int y = 0; y < view.image.rows; ++y)
      for (int x = 0; x < view.image.cols; ++x)
        if (!view.mask.at<uint8_t>(y, x))
          view.image.at<cv::Vec3b>(y, x) = cv::Vec3b::all((x / 3 + y / 3) % 2 ? 250 : 10);
  const Shot shot = ShotFrom({2.2, 2.0, 0.4});
  const TextureView truth = Photograph(sphere, shot, "truth");
  struct Result {
    double psnr, seam_rms;
    int drops;
  };
  auto texture = [&](const TextureOptions& options) {
    const TextureResult tex = BuildTexture(inflated, views, options);
    cv::Mat rendered;
    const cv::Mat image = RenderTextured(inflated, tex, shot, &rendered);
    return Result{Psnr(image, truth.image, Interior(truth.mask) & rendered),
                  tex.summary.seam_rms_before, tex.summary.num_silhouette_drops};
  };
  TextureOptions off;
  off.silhouette_margin_faces = 0;
  const Result without = texture(off), with = texture({});
  RecordProperty("psnr_db", std::to_string(without.psnr) + " -> " + std::to_string(with.psnr));
  RecordProperty("seam_rms",
                 std::to_string(without.seam_rms) + " -> " + std::to_string(with.seam_rms));
  EXPECT_EQ(without.drops, 0);
  EXPECT_GT(with.drops, 0);
  EXPECT_GT(with.psnr, without.psnr + 0.8) << "29.5 -> 30.8 dB when written";
  EXPECT_LT(with.seam_rms, 0.6 * without.seam_rms) << "22.2 -> 8.8 when written";
}

TEST(BuildTexture, AnOccluderInOnePhotoIsRejected) {
  const TriangleMesh sphere = testing::Icosphere(4);
  std::vector<Eigen::Vector3d> eyes = SurroundingEyes();
  const Eigen::Vector3d occluded_eye(4.5, 0.3, 0.6);  // the closest view of the +x side
  eyes.push_back(occluded_eye);
  std::vector<TextureView> views = PhotographAll(sphere, eyes);
  TextureView& spoiled = views.back();
  const cv::Mat clean = spoiled.image.clone();
  const cv::Rect blob(130, 90, 60, 60);  // on the sphere's image, which the mesh does not know of
  spoiled.image(blob).setTo(cv::Scalar(0, 0, 255));
  cv::Mat in_blob(clean.size(), CV_8UC1, cv::Scalar(0));
  in_blob(blob).setTo(255);
  auto blob_psnr = [&](const TextureOptions& options, int* rejections) {
    const TextureResult tex = BuildTexture(sphere, views, options);
    *rejections = tex.summary.num_outlier_rejections;
    cv::Mat rendered;
    const cv::Mat image = RenderTextured(sphere, tex, ShotFrom(occluded_eye), &rendered);
    return Psnr(image, clean, in_blob & Interior(rendered));
  };
  TextureOptions keep_all;
  keep_all.outlier_min_distance = 10;  // farther than any two colours: nothing is rejected
  int rejected = 0, rejected_none = 0;
  const double with = blob_psnr({}, &rejected), without = blob_psnr(keep_all, &rejected_none);
  RecordProperty("occluded_region_psnr_db",
                 std::to_string(without) + " -> " + std::to_string(with));
  EXPECT_EQ(rejected_none, 0);
  EXPECT_GT(rejected, 0);
  EXPECT_LT(without, 20)  // 16.8 dB: the seam blend mixes other views in near its seams
      << "the spoiled photo is the best view: it must be chosen without the test";
  EXPECT_GT(with, 28);
}

TEST(BuildTexture, BadInputIsAClearError) {
  const TriangleMesh sphere = testing::Icosphere(2);
  EXPECT_THROW(BuildTexture(sphere, {}, {}), InputError);
  EXPECT_THROW(BuildTexture(TriangleMesh{}, PhotographAll(sphere, {{4, 0, 0}}), {}), InputError);
  // Cameras that look at the sphere from inside out: nothing faces them.
  std::vector<TextureView> views = PhotographAll(sphere, {{4, 0, 0}});
  views[0].cam_from_world = LookAt({10, 0, 0}, {20, 0, 0}, Eigen::Vector3d::UnitZ());
  EXPECT_THROW(BuildTexture(sphere, views, {}), Error);
  TextureOptions bad;
  bad.atlas_size = 1000;
  EXPECT_THROW(bad.Check(), InputError);
}

// The vertices a glTF exporter writes: one per distinct (mesh vertex, UV).
size_t SplitVertices(const TriangleMesh& mesh, const TextureResult& tex) {
  std::set<std::tuple<int, float, float>> split;
  for (size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      split.emplace(mesh.faces[f][k], tex.corner_uvs[3 * f + k].x(), tex.corner_uvs[3 * f + k].y());
  return split.size();
}

// A sphere whose vertices are moved radially at random (by up to `amplitude` of the radius):
// face normals scatter by tens of degrees, as on a reconstructed mesh.
TriangleMesh NoisySphere(int levels, float amplitude) {
  TriangleMesh mesh = testing::Icosphere(levels);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-amplitude, amplitude);
  for (Eigen::Vector3f& v : mesh.vertices) v *= 1 + u(rng);
  return mesh;
}

TEST(BuildTexture, OneViewSeeingEveryFaceGivesOneChart) {
  // A cap of the sphere that one camera sees whole, and two more cameras nearly as well.
  TriangleMesh sphere = testing::Icosphere(4);
  TriangleMesh cap;
  cap.vertices = sphere.vertices;
  for (const Eigen::Vector3i& f : sphere.faces)
    if ((sphere.vertices[f[0]] + sphere.vertices[f[1]] + sphere.vertices[f[2]]).x() > 3 * 0.6f)
      cap.faces.push_back(f);
  const TextureResult one = BuildTexture(cap, PhotographAll(cap, {{4, 0, 0}}), {});
  EXPECT_EQ(one.summary.num_charts, 1);
  const TextureResult three =
      BuildTexture(cap, PhotographAll(cap, {{4, 0, 0}, {3.9, 0.8, 0.3}, {3.9, -0.6, -0.5}}), {});
  EXPECT_EQ(three.summary.num_unseen_faces, 0);
  // Every view sees every face: no reason for confetti. The cap's rim is the mask border of the
  // frontal view, so the rim faces a side view sees farther inside its mask take that view
  // (silhouette_margin_faces): one chart per view at most.
  EXPECT_LE(three.summary.num_charts, 3) << "confetti";
  TextureOptions no_margin;
  no_margin.silhouette_margin_faces = 0;
  const TextureResult three_no_margin = BuildTexture(
      cap, PhotographAll(cap, {{4, 0, 0}, {3.9, 0.8, 0.3}, {3.9, -0.6, -0.5}}), no_margin);
  EXPECT_LE(three_no_margin.summary.num_charts, 2) << "confetti";
}

TEST(BuildTexture, ChartsStayFewOnANoisyMesh) {
  // Noisy normals give each face its own set of candidate views; per-face choices (the best view,
  // or ICM from it) make confetti. The labelling and the chart merging must not.
  const TriangleMesh mesh = NoisySphere(4, 0.015f);
  const std::vector<TextureView> views = PhotographAll(mesh, SurroundingEyes());
  const TextureResult tex = BuildTexture(mesh, views, {});
  const size_t split = SplitVertices(mesh, tex);
  RecordProperty("charts", tex.summary.num_charts);
  RecordProperty("split_vertices_ratio", std::to_string(double(split) / mesh.vertices.size()));
  EXPECT_LE(tex.summary.num_charts, 40) << "5120 faces, 16 views";
  EXPECT_LT(double(split) / mesh.vertices.size(), 1.3);
  // Still the texture of those photos.
  const Shot held_out = ShotFrom({2.2, 2.0, 0.4});
  const TextureView truth = Photograph(mesh, held_out, "truth");
  cv::Mat rendered;
  const cv::Mat image = RenderTextured(mesh, tex, held_out, &rendered);
  const double psnr = Psnr(image, truth.image, Interior(rendered));
  RecordProperty("held_out_psnr_db", std::to_string(psnr));
  EXPECT_GT(psnr, 35);
}

// Squares of 8 known colours, 0.25 wide in x/y/z: sharp edges everywhere.
cv::Vec3b Checker(const Eigen::Vector3f& p) {
  const int i = static_cast<int>(std::floor(p.x() * 4) + std::floor(p.y() * 4) * 3 +
                                 std::floor(p.z() * 4) * 5);
  static const cv::Vec3b kColours[8] = {{200, 40, 40},   {40, 200, 40},  {40, 40, 200},
                                        {200, 200, 40},  {200, 40, 200}, {40, 200, 200},
                                        {230, 230, 230}, {20, 20, 20}};
  return kColours[((i % 8) + 8) % 8];
}

TEST(BuildTexture, CheckerOfKnownColoursIsReproduced) {
  const TriangleMesh sphere = testing::Icosphere(5);
  const TextureResult tex =
      BuildTexture(sphere, PhotographAll(sphere, SurroundingEyes(), Checker), {});
  EXPECT_EQ(tex.summary.num_unseen_faces, 0);
  const Shot held_out = ShotFrom({2.2, 2.0, 0.4});
  const TextureView truth = Photograph(sphere, held_out, "truth", Checker);
  cv::Mat rendered;
  const cv::Mat image = RenderTextured(sphere, tex, held_out, &rendered);
  // Away from the squares' edges (2 px) the colour is the square's, within a few levels.
  cv::Mat edges, grey;
  cv::cvtColor(truth.image, grey, cv::COLOR_BGR2GRAY);
  cv::Canny(grey, edges, 10, 30);
  cv::dilate(edges, edges, cv::Mat::ones(5, 5, CV_8UC1));
  const cv::Mat flat = Interior(rendered) & ~edges;
  ASSERT_GT(cv::countNonZero(flat), 5000);
  int wrong = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (flat.at<uint8_t>(y, x) && cv::norm(cv::Vec3f(image.at<cv::Vec3b>(y, x)) -
                                             cv::Vec3f(truth.image.at<cv::Vec3b>(y, x))) > 12)
        ++wrong;
  EXPECT_LT(wrong, cv::countNonZero(flat) / 200) << wrong << " of " << cv::countNonZero(flat);
  const double psnr = Psnr(image, truth.image, Interior(rendered));
  RecordProperty("checker_psnr_db", std::to_string(psnr));
  EXPECT_GT(psnr, 20) << "edges included (resampled twice): measured 22.7 dB when written";
}

TEST(MinCut, MatchesBruteForceOnSmallGraphs) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> cost(-2, 3), positive(0, 2);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 2 + trial % 7;
    std::vector<std::array<double, 2>> unary(n);
    std::vector<std::tuple<int, int, double>> pairs;
    texture_internal::MinCut cut(n);
    for (int i = 0; i < n; ++i) {
      unary[i] = {cost(rng), cost(rng)};
      cut.AddUnary(i, unary[i][0], unary[i][1]);
    }
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (i != j && positive(rng) < 0.8) {
          pairs.emplace_back(i, j, positive(rng));
          cut.AddPairwise(i, j, std::get<2>(pairs.back()));
        }
    const double energy = cut.Solve();
    double best = 1e30;
    int best_mask = 0;
    for (int mask = 0; mask < (1 << n); ++mask) {  // bit set: sink side
      double e = 0;
      for (int i = 0; i < n; ++i) e += unary[i][(mask >> i) & 1];
      for (const auto& [i, j, c] : pairs)
        if (!((mask >> i) & 1) && ((mask >> j) & 1)) e += c;
      if (e < best) {
        best = e;
        best_mask = mask;
      }
    }
    ASSERT_NEAR(energy, best, 1e-9) << "trial " << trial;
    double e = 0;  // the returned partition has the minimum energy (ties may differ)
    for (int i = 0; i < n; ++i) e += unary[i][cut.OnSinkSide(i)];
    for (const auto& [i, j, c] : pairs)
      if (!cut.OnSinkSide(i) && cut.OnSinkSide(j)) e += c;
    ASSERT_NEAR(e, best, 1e-9) << "trial " << trial << ", brute-force partition " << best_mask;
  }
}

TEST(CornerUvs, RoundTripAndMalformedFiles) {
  const std::vector<Eigen::Vector2f> uvs = {{0, 0},       {0.5f, 0.25f}, {1, 1},
                                            {0.1f, 0.2f}, {0.3f, 0.4f},  {0.5f, 0.6f}};
  const std::string bytes = SerializeCornerUvs(uvs);
  EXPECT_EQ(bytes.size(), 16 + 6 * 8u);
  EXPECT_EQ(ParseCornerUvs(bytes), uvs);
  EXPECT_THROW(ParseCornerUvs(bytes.substr(0, bytes.size() - 4)), Error);
  EXPECT_THROW(ParseCornerUvs("garbage"), Error);
  std::string wrong_version = bytes;
  wrong_version[4] = 7;
  EXPECT_THROW(ParseCornerUvs(wrong_version), Error);
}

TEST(IsHeldOutView, EveryKthView) {
  EXPECT_FALSE(IsHeldOutView(0, 0));
  EXPECT_FALSE(IsHeldOutView(3, 0));
  EXPECT_FALSE(IsHeldOutView(0, 4));
  EXPECT_TRUE(IsHeldOutView(3, 4));
  EXPECT_TRUE(IsHeldOutView(7, 4));
  EXPECT_FALSE(IsHeldOutView(8, 4));
}

}  // namespace
}  // namespace handrig

#include "handrig/keypoints/joints3d.h"

#include <ceres/ceres.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>

#include "handrig/core/error.h"
#include "handrig/core/log.h"
#include "handrig/core/median.h"
#include "handrig/geometry/hand_proportions.h"

namespace handrig {

void Joints3dOptions::Describe(Fields& f) {
  f("min_point_confidence", min_point_confidence, "2D points below this confidence are not used");
  f("min_presence", min_presence, "hands below this presence score are not used");
  f("inlier_threshold", inlier_threshold,
    "reprojection inlier limit, fraction of the hand's size in the image");
  f("min_inlier_threshold_px", min_inlier_threshold_px, "lower bound of that limit, px");
  f("min_triangulation_angle_deg", min_triangulation_angle_deg,
    "two-view hypotheses with less parallax are skipped, degrees");
  f("max_ransac_pairs", max_ransac_pairs, "view pairs tried per joint");
  f("max_view_error", max_view_error,
    "a view's hand is dropped when its median reprojection error exceeds this fraction of its "
    "size");
  f("max_view_outlier_fraction", max_view_outlier_fraction,
    "... or when more than this fraction of its joints are off by twice the inlier limit");
  f("depth_search_radius_px", depth_search_radius_px, "hole search radius in the depth map, px");
  f("base_detection_sd_hand_mm", base_detection_sd_hand_mm,
    "uncertainty of a detected digit base or wrist along its bone; mm at a 185 mm hand");
  f("base_proportion_sd_hand_mm", base_proportion_sd_hand_mm,
    "adults' spread of a bone's share of the hand length: beyond it the bases move toward the "
    "proportions (0: off); mm at a 185 mm hand");
  f("nominal_hand_length_m", nominal_hand_length_m,
    "scale without a metric reference: wrist to middle fingertip along the finger, metres");
}

void Joints3dOptions::Check() const {
  Require(min_point_confidence >= 0 && min_point_confidence <= 1,
          "keypoints3d.min_point_confidence", "in [0, 1]");
  Require(min_presence >= 0 && min_presence <= 1, "keypoints3d.min_presence", "in [0, 1]");
  Require(inlier_threshold > 0 && inlier_threshold < 1, "keypoints3d.inlier_threshold",
          "in (0, 1)");
  Require(min_inlier_threshold_px > 0, "keypoints3d.min_inlier_threshold_px", "> 0");
  Require(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 90,
          "keypoints3d.min_triangulation_angle_deg", "in [0, 90)");
  Require(max_ransac_pairs >= 1, "keypoints3d.max_ransac_pairs", ">= 1");
  Require(max_view_error > 0, "keypoints3d.max_view_error", "> 0");
  Require(max_view_outlier_fraction > 0 && max_view_outlier_fraction <= 1,
          "keypoints3d.max_view_outlier_fraction", "in (0, 1]");
  Require(base_detection_sd_hand_mm > 0, "keypoints3d.base_detection_sd_hand_mm", "> 0");
  Require(base_proportion_sd_hand_mm >= 0, "keypoints3d.base_proportion_sd_hand_mm", ">= 0");
  Require(nominal_hand_length_m >= 0.05 && nominal_hand_length_m <= 0.4,
          "keypoints3d.nominal_hand_length_m", "in [0.05, 0.4]");
  Require(depth_search_radius_px >= 0 && depth_search_radius_px <= 20,
          "keypoints3d.depth_search_radius_px", "in [0, 20]");
}

double MiddleFingerChainLength(const std::array<Joint3d, kNumHandJoints>& joints) {
  double length = 0;
  for (int j : {9, 10, 11, 12}) {
    const int parent = ParentJoint(j);
    if (joints[j].source == JointSource::kMissing || joints[parent].source == JointSource::kMissing)
      return 0;
    length += (joints[j].position - joints[parent].position).norm();
  }
  return length;
}

bool TriangulatePoint(const std::vector<const Camera*>& cameras,
                      const std::vector<const Rigid3d*>& poses,
                      const std::vector<Eigen::Vector2d>& pixels, Eigen::Vector3d* point) {
  const int n = static_cast<int>(pixels.size());
  if (n < 2) return false;
  Eigen::MatrixXd a(2 * n, 4);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d x = NormalizedFromImage(*cameras[i], pixels[i]);
    const Eigen::Matrix<double, 3, 4> p = poses[i]->ToMatrix();
    a.row(2 * i) = x.x() * p.row(2) - p.row(0);
    a.row(2 * i + 1) = x.y() * p.row(2) - p.row(1);
  }
  const Eigen::Vector4d h =
      Eigen::JacobiSVD<Eigen::MatrixXd>(a, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return false;
  *point = h.head<3>() / h.w();
  for (int i = 0; i < n; ++i)
    if ((*poses[i] * *point).z() <= 0) return false;
  return point->allFinite();
}

double SampleDepth(const FloatMap& depth, const Camera& camera, const Eigen::Vector2d& pixel,
                   int search_radius) {
  if (depth.width == 0 || camera.width == 0) return 0;
  const double scale = static_cast<double>(depth.width) / camera.width;
  const double x = pixel.x() * scale - 0.5, y = pixel.y() * scale - 0.5;  // map pixel centres
  const int c0 = static_cast<int>(std::floor(x)), r0 = static_cast<int>(std::floor(y));
  const double fx = x - c0, fy = y - r0;
  double sum = 0, weight = 0;
  for (int dr = 0; dr < 2; ++dr)
    for (int dc = 0; dc < 2; ++dc) {
      if (!depth.Contains(r0 + dr, c0 + dc)) continue;
      const float d = depth.at(r0 + dr, c0 + dc);
      if (d <= 0) continue;
      const double w = (dr ? fy : 1 - fy) * (dc ? fx : 1 - fx);
      sum += w * d;
      weight += w;
    }
  if (weight > 0.5) return sum / weight;
  std::vector<float> found;
  const int rc = static_cast<int>(std::lround(y)), cc = static_cast<int>(std::lround(x));
  for (int r = rc - search_radius; r <= rc + search_radius; ++r)
    for (int c = cc - search_radius; c <= cc + search_radius; ++c)
      if (depth.Contains(r, c) && depth.at(r, c) > 0) found.push_back(depth.at(r, c));
  if (found.empty()) return 0;
  std::nth_element(found.begin(), found.begin() + found.size() / 2, found.end());
  return found[found.size() / 2];
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr double kDegree = M_PI / 180;

// One confident 2D point of one joint.
struct Observation {
  int view = 0;
  Eigen::Vector2d pixel;
  double confidence = 0;
  double threshold_px = 0;  // inlier limit in this view
};

double ReprojectionError(const JointView& view, const Eigen::Vector3d& point,
                         const Eigen::Vector2d& pixel) {
  Eigen::Vector2d projected;
  if (!ProjectWorldPoint(view.camera, view.cam_from_world, point, &projected))
    return std::numeric_limits<double>::infinity();
  return (projected - pixel).norm();
}

struct ReprojectionCost {
  ReprojectionCost(const Camera& camera, const Rigid3d& pose, const Eigen::Vector2d& pixel,
                   double weight)
      : pose(pose), weight(weight) {
    normalised = NormalizedFromImage(camera, pixel);
    focal = 0.5 * (FocalLengthX(camera) + FocalLengthY(camera));
  }
  template <typename T>
  bool operator()(const T* point, T* residual) const {
    const Eigen::Matrix<T, 3, 1> x =
        pose.rotation.cast<T>() * Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point) +
        pose.translation.cast<T>();
    if (x.z() <= T(0)) return false;
    residual[0] = T(weight * focal) * (x.x() / x.z() - T(normalised.x()));
    residual[1] = T(weight * focal) * (x.y() / x.z() - T(normalised.y()));
    return true;
  }
  Rigid3d pose;
  Eigen::Vector2d normalised;
  double focal = 1, weight = 1;
};

class JointEstimator {
 public:
  JointEstimator(const std::vector<JointView>& views, const Joints3dOptions& options)
      : views_(views), options_(options) {}

  // RANSAC + refinement of one joint; false when no hypothesis has two inliers.
  bool Triangulate(const std::vector<Observation>& obs, Eigen::Vector3d* point,
                   std::vector<int>* inliers) const {
    const std::vector<std::pair<int, int>> pairs = CandidatePairs(static_cast<int>(obs.size()));
    double best_score = std::numeric_limits<double>::infinity();
    for (const auto& [i, j] : pairs) {
      Eigen::Vector3d x;
      if (!TriangulateFrom(obs, {i, j}, &x) || Parallax(obs[i], obs[j], x) < MinAngle()) continue;
      const double score = Score(obs, x);
      if (score < best_score) {
        best_score = score;
        *point = x;
      }
    }
    if (!std::isfinite(best_score)) return false;
    for (int round = 0; round < 2; ++round) {
      *inliers = Inliers(obs, *point);
      if (inliers->size() < 2) return false;
      Refine(obs, *inliers, point);
    }
    *inliers = Inliers(obs, *point);
    return inliers->size() >= 2;
  }

  double MinAngle() const { return options_.min_triangulation_angle_deg * kDegree; }

 private:
  std::vector<std::pair<int, int>> CandidatePairs(int n) const {
    std::vector<std::pair<int, int>> pairs;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
    if (static_cast<int>(pairs.size()) > options_.max_ransac_pairs) {
      std::mt19937 rng(12345);  // deterministic: the same inputs give the same joints
      std::shuffle(pairs.begin(), pairs.end(), rng);
      pairs.resize(options_.max_ransac_pairs);
    }
    return pairs;
  }

  bool TriangulateFrom(const std::vector<Observation>& obs, const std::vector<int>& which,
                       Eigen::Vector3d* point) const {
    std::vector<const Camera*> cameras;
    std::vector<const Rigid3d*> poses;
    std::vector<Eigen::Vector2d> pixels;
    for (int k : which) {
      cameras.push_back(&views_[obs[k].view].camera);
      poses.push_back(&views_[obs[k].view].cam_from_world);
      pixels.push_back(obs[k].pixel);
    }
    return TriangulatePoint(cameras, poses, pixels, point);
  }

  double Parallax(const Observation& a, const Observation& b, const Eigen::Vector3d& x) const {
    const Eigen::Vector3d ra = x - CameraCenter(views_[a.view].cam_from_world);
    const Eigen::Vector3d rb = x - CameraCenter(views_[b.view].cam_from_world);
    return std::acos(std::clamp(ra.normalized().dot(rb.normalized()), -1.0, 1.0));
  }

  // MSAC: truncated squared errors relative to each view's threshold, weighted by confidence.
  double Score(const std::vector<Observation>& obs, const Eigen::Vector3d& x) const {
    double score = 0;
    for (const Observation& o : obs) {
      const double e = ReprojectionError(views_[o.view], x, o.pixel) / o.threshold_px;
      score += o.confidence * std::min(e * e, 1.0);
    }
    return score;
  }

  std::vector<int> Inliers(const std::vector<Observation>& obs, const Eigen::Vector3d& x) const {
    std::vector<int> inliers;
    for (int k = 0; k < static_cast<int>(obs.size()); ++k)
      if (ReprojectionError(views_[obs[k].view], x, obs[k].pixel) <= obs[k].threshold_px)
        inliers.push_back(k);
    return inliers;
  }

  void Refine(const std::vector<Observation>& obs, const std::vector<int>& inliers,
              Eigen::Vector3d* point) const {
    double p[3] = {point->x(), point->y(), point->z()};
    ceres::Problem problem;
    for (int k : inliers) {
      const Observation& o = obs[k];
      const JointView& v = views_[o.view];
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3>(
          new ReprojectionCost(v.camera, v.cam_from_world, o.pixel, std::sqrt(o.confidence)));
      problem.AddResidualBlock(cost, new ceres::CauchyLoss(o.threshold_px / 2), p);
    }
    ceres::Solver::Options solver;
    solver.max_num_iterations = 50;
    solver.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    const Eigen::Vector3d refined(p[0], p[1], p[2]);
    if (summary.IsSolutionUsable() && refined.allFinite()) *point = refined;
  }

  const std::vector<JointView>& views_;
  const Joints3dOptions& options_;
};

// The handedness most views agree on, weighted by presence × handedness score.
std::pair<Handedness, double> MajorityHandedness(const std::vector<JointView>& views,
                                                 double min_presence) {
  double left = 0, right = 0;
  for (const JointView& v : views)
    for (const HandObservation& h : v.hands) {
      if (h.presence < min_presence) continue;
      (h.handedness == Handedness::kLeft ? left : right) += h.presence * h.handedness_score;
    }
  const double total = left + right;
  if (total <= 0) return {Handedness::kRight, 0};
  return left > right ? std::pair{Handedness::kLeft, left / total}
                      : std::pair{Handedness::kRight, right / total};
}

class Reconstruction {
 public:
  Reconstruction(const std::vector<JointView>& views, const Joints3dOptions& options)
      : views_(views), options_(options), estimator_(views, options), chosen_(views.size(), -1) {}

  Joints3dResult Run() {
    auto [handedness, agreement] = MajorityHandedness(views_, options_.min_presence);
    result_.handedness = handedness;
    result_.handedness_agreement = agreement;
    ChooseByHandedness();
    if (CountChosen() < 2)
      throw Error("a hand was found in fewer than two photos",
                  "3D joints need the hand detected in at least two views",
                  "photograph the whole hand from more directions, in even light; check "
                  "keypoints/overlays/");
    EstimateAll();
    ChooseByAgreement();
    EstimateAll();
    FillFromDepth();
    PlaceBases();
    Finish();
    return result_;
  }

 private:
  void ChooseByHandedness() {
    for (size_t v = 0; v < views_.size(); ++v) {
      double best = -1;
      for (size_t h = 0; h < views_[v].hands.size(); ++h) {
        const HandObservation& hand = views_[v].hands[h];
        if (hand.presence < options_.min_presence || hand.handedness != result_.handedness)
          continue;
        if (hand.presence > best) {
          best = hand.presence;
          chosen_[v] = static_cast<int>(h);
        }
      }
    }
  }

  // Per view, the candidate (of any handedness label: the label itself can be wrong) whose
  // keypoints agree best with the current joints; none when even the best disagrees.
  void ChooseByAgreement() {
    for (size_t v = 0; v < views_.size(); ++v) {
      double best = std::numeric_limits<double>::infinity();
      bool any = false;
      chosen_[v] = -1;
      for (size_t h = 0; h < views_[v].hands.size(); ++h) {
        const HandObservation& hand = views_[v].hands[h];
        if (hand.presence < options_.min_presence) continue;
        any = true;
        const double error = ViewError(views_[v], hand);
        if (error < best) {
          best = error;
          chosen_[v] = static_cast<int>(h);
        }
      }
      if (any && best > options_.max_view_error) {
        result_.views_rejected.push_back(views_[v].name);
        spdlog::debug("keypoints3d: the hand in {} disagrees with the other views: not used",
                      views_[v].name);
        chosen_[v] = -1;
      }
    }
  }

  // How badly a hand disagrees with the current joints, as a fraction of its 2D size: the
  // median reprojection error, or infinity when too many of its joints are far off (two fingers
  // swapped leave the median small but a third of the joints wrong).
  double ViewError(const JointView& view, const HandObservation& hand) const {
    const double size = HandSizePx(hand.points);
    std::vector<double> errors;
    for (int j = 0; j < kNumHandJoints; ++j)
      if (result_.joints[j].source == JointSource::kTriangulated)
        errors.push_back(ReprojectionError(view, result_.joints[j].position, hand.points[j]) /
                         size);
    if (errors.empty()) return std::numeric_limits<double>::infinity();
    const double far = 2 * std::max(options_.inlier_threshold,
                                    options_.min_inlier_threshold_px / size);  // twice RANSAC's
    const auto far_off =
        std::count_if(errors.begin(), errors.end(), [&](double e) { return e > far; });
    if (far_off > options_.max_view_outlier_fraction * errors.size())
      return std::numeric_limits<double>::infinity();
    return UpperMedian(errors, kNaN);
  }

  int CountChosen() const {
    return static_cast<int>(
        std::count_if(chosen_.begin(), chosen_.end(), [](int c) { return c >= 0; }));
  }

  std::vector<Observation> ObservationsOf(int joint) const {
    std::vector<Observation> obs;
    for (size_t v = 0; v < views_.size(); ++v) {
      if (chosen_[v] < 0) continue;
      const HandObservation& hand = views_[v].hands[chosen_[v]];
      if (hand.confidence[joint] < options_.min_point_confidence) continue;
      const double threshold = std::max(options_.min_inlier_threshold_px,
                                        options_.inlier_threshold * HandSizePx(hand.points));
      obs.push_back({static_cast<int>(v), hand.points[joint], hand.confidence[joint], threshold});
    }
    return obs;
  }

  void EstimateAll() {
    for (int j = 0; j < kNumHandJoints; ++j) {
      Joint3d& joint = result_.joints[j];
      joint = Joint3d{};
      observations_[j] = ObservationsOf(j);
      joint.num_observations = static_cast<int>(observations_[j].size());
      Eigen::Vector3d x;
      std::vector<int> inliers;
      if (!estimator_.Triangulate(observations_[j], &x, &inliers)) continue;
      joint.position = x;
      joint.source = JointSource::kTriangulated;
      double squared = 0, confidence = 0;
      std::vector<double> offsets;
      for (int k : inliers) {
        const Observation& o = observations_[j][k];
        const JointView& view = views_[o.view];
        joint.views.push_back(view.name);
        const double e = ReprojectionError(view, x, o.pixel);
        squared += e * e;
        confidence += o.confidence;
        const double skin =
            SampleDepth(view.depth, view.camera, o.pixel, options_.depth_search_radius_px);
        if (skin > 0)
          offsets.push_back(RayDistance(view, o.pixel, x) -
                            RayDistanceAtDepth(view, o.pixel, skin));
      }
      joint.reprojection_rms_px = std::sqrt(squared / inliers.size());
      joint.confidence = confidence / joint.num_observations;
      joint.skin_offset = UpperMedian(offsets, kNaN);
    }
  }

  // Distance from the camera centre to `x` along the ray of `pixel` (x projected on the ray).
  static double RayDistance(const JointView& view, const Eigen::Vector2d& pixel,
                            const Eigen::Vector3d& x) {
    const Eigen::Vector3d ray = CameraRayFromImage(view.camera, pixel).normalized();
    return ray.dot(view.cam_from_world * x);
  }
  static double RayDistanceAtDepth(const JointView& view, const Eigen::Vector2d& pixel,
                                   double depth) {
    return (CameraRayFromImage(view.camera, pixel) * depth).norm();
  }

  // The typical skin-to-centre offset of joint `j`: the median over the triangulated joints at
  // the same place along the other fingers (tips are thinner than knuckles), else over all.
  double InsetFor(int j) const {
    const auto place = [](int k) { return k == 0 ? -1 : (k - 1) % 4; };
    std::vector<double> same_place, all;
    for (int k = 0; k < kNumHandJoints; ++k) {
      const Joint3d& other = result_.joints[k];
      if (other.source != JointSource::kTriangulated || !std::isfinite(other.skin_offset)) continue;
      all.push_back(other.skin_offset);
      if (place(k) == place(j)) same_place.push_back(other.skin_offset);
    }
    const double inset = UpperMedian(same_place.empty() ? all : same_place, kNaN);
    return std::isfinite(inset) ? std::max(0.0, inset) : 0;
  }

  // A joint seen confidently in one view only (or whose views do not agree): its skin point in
  // the most confident view, pushed back along the ray by the typical offset (InsetFor).
  void FillFromDepth() {
    for (int j = 0; j < kNumHandJoints; ++j) {
      Joint3d& joint = result_.joints[j];
      if (joint.source != JointSource::kMissing) continue;
      const Observation* best = nullptr;
      double best_depth = 0;
      for (const Observation& o : observations_[j]) {
        const JointView& view = views_[o.view];
        const double d =
            SampleDepth(view.depth, view.camera, o.pixel, options_.depth_search_radius_px);
        if (d > 0 && (!best || o.confidence > best->confidence)) {
          best = &o;
          best_depth = d;
        }
      }
      if (!best) continue;
      const JointView& view = views_[best->view];
      const double inset = InsetFor(j);
      const Eigen::Vector3d ray = CameraRayFromImage(view.camera, best->pixel);
      const Eigen::Vector3d in_camera = ray * best_depth + ray.normalized() * inset;
      joint.position = view.cam_from_world.Inverse() * in_camera;
      joint.source = JointSource::kDepth;
      joint.views = {view.name};
      joint.confidence = best->confidence / std::max(1, joint.num_observations);
      joint.skin_offset = inset;
    }
  }

  // MediaPipe's bases and wrist toward the fingertips: back along their bones where the hand's
  // proportions disagree (geometry/hand_proportions.h).
  void PlaceBases() {
    std::array<Eigen::Vector3d, kNumHandJoints> positions;
    std::array<bool, kNumHandJoints> known;
    std::array<double, kNumHandJoints> confidence;
    for (int j = 0; j < kNumHandJoints; ++j) {
      positions[j] = result_.joints[j].position;
      known[j] = result_.joints[j].source != JointSource::kMissing;
      confidence[j] = result_.joints[j].confidence;
    }
    const double hand_length = EstimateHandLength(positions, known, &confidence);
    const double hand_mm = hand_length / kReferenceHandMm;
    ProportionPrior prior;
    prior.detection_sd = options_.base_detection_sd_hand_mm * hand_mm;
    prior.proportion_sd = options_.base_proportion_sd_hand_mm * hand_mm;
    PlaceBasesByProportions(prior, hand_length, known, &positions);
    for (int j = 0; j < kNumHandJoints; ++j) {
      const double moved = (positions[j] - result_.joints[j].position).norm();
      if (moved > 0)
        spdlog::debug("keypoints3d: {} moved {:.2f} hand-mm along its bone by the proportions",
                      HandJointName(j), moved / hand_mm);
      result_.joints[j].position = positions[j];
    }
  }

  void Finish() {
    for (size_t v = 0; v < views_.size(); ++v)
      if (chosen_[v] >= 0) result_.views_used.push_back(views_[v].name);
    int triangulated = 0;
    for (int j = 0; j < kNumHandJoints; ++j) {
      const Joint3d& joint = result_.joints[j];
      triangulated += joint.source == JointSource::kTriangulated;
      if (joint.source == JointSource::kMissing)
        result_.warnings.push_back(std::string(HandJointName(j)) + " was not found");
      else if (joint.source == JointSource::kDepth)
        result_.warnings.push_back(std::string(HandJointName(j)) +
                                   " seen in one view only: placed from its depth map");
      else if (joint.skin_offset < -0.0)
        spdlog::debug("keypoints3d: {} lies in front of the skin by {:.4f}", HandJointName(j),
                      -joint.skin_offset);
    }
    if (triangulated == 0)
      throw Error("no hand joint could be triangulated",
                  "the detected 2D keypoints of different photos do not agree on any 3D point",
                  "check keypoints/overlays/ for wrong detections; photograph the hand from "
                  "more directions");
    const double length = MiddleFingerChainLength(result_.joints);
    if (length > 0) {
      result_.metres_per_unit = options_.nominal_hand_length_m / length;
    } else {
      result_.warnings.push_back("the middle finger is incomplete: scale unknown, 1 m per unit");
    }
    if (result_.handedness_agreement < 0.8)
      result_.warnings.push_back(
          "the photos disagree on left or right hand (" +
          std::to_string(static_cast<int>(100 * result_.handedness_agreement)) + " % agree)");
  }

  const std::vector<JointView>& views_;
  const Joints3dOptions& options_;
  JointEstimator estimator_;
  std::vector<int> chosen_;  // per view: index of the hand used, -1 for none
  std::array<std::vector<Observation>, kNumHandJoints> observations_;
  Joints3dResult result_;
};

}  // namespace

Joints3dResult EstimateJoints3d(const std::vector<JointView>& views,
                                const Joints3dOptions& options) {
  options.Check();
  return Reconstruction(views, options).Run();
}

nlohmann::json ToJson(const Joints3dResult& result) {
  nlohmann::json joints = nlohmann::json::array();
  for (int j = 0; j < kNumHandJoints; ++j) {
    const Joint3d& joint = result.joints[j];
    joints.push_back(
        {{"index", j},
         {"name", HandJointName(j)},
         {"parent", ParentJoint(j)},
         {"position", {joint.position.x(), joint.position.y(), joint.position.z()}},
         {"source", EnumToString(joint.source)},
         {"views", joint.views},
         {"num_observations", joint.num_observations},
         {"reprojection_rms_px", joint.reprojection_rms_px},
         {"confidence", joint.confidence},
         {"skin_offset", std::isfinite(joint.skin_offset) ? nlohmann::json(joint.skin_offset)
                                                          : nlohmann::json(nullptr)}});
  }
  return {{"frame", "the sparse model's world frame and units (WS/sparse)"},
          {"metres_per_unit", result.metres_per_unit},
          {"scale_source", result.scale_source},
          {"handedness", EnumToString(result.handedness)},
          {"handedness_agreement", result.handedness_agreement},
          {"joints", joints},
          {"views_used", result.views_used},
          {"views_rejected", result.views_rejected},
          {"warnings", result.warnings}};
}

double HandSizePx(const std::array<Eigen::Vector2d, kNumHandJoints>& points) {
  Eigen::Vector2d lo = points[0], hi = points[0];
  for (const Eigen::Vector2d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

}  // namespace handrig

#include "handrig/keypoints/hand_detector.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"
#include "handrig/keypoints/models.h"
#include "handrig/keypoints/tflite.h"

namespace handrig {
namespace {

constexpr int kPalmSize = 192;
constexpr int kLandmarkSize = 224;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Fills `tensor` (1 x n x n x 3, RGB in [0, 1]) with the rotated square `roi` of the image,
// bilinear, like MediaPipe's ImageToTensorCalculator. When the ROI is much larger than n pixels
// the region is first reduced with area averaging (MediaPipe samples bilinearly, which aliases
// at the 5-10x reductions of a full photo to 192 px).
void CropToTensor(const cv::Mat& bgr, const HandRoi& roi, int n, int border,
                  tflite::Tensor* tensor) {
  // Tensor pixel (u, v) (OpenCV: centres at integers) -> image point in continuous coordinates
  // (pixel centres at +0.5): roi.center + roi.size * R * ((u + 0.5) / n - 0.5, ...).
  const double c = std::cos(roi.rotation), s = std::sin(roi.rotation), k = roi.size / n;
  const double a0 = 0.5 / n - 0.5;
  double ox = roi.center.x() + roi.size * (c * a0 - s * a0);
  double oy = roi.center.y() + roi.size * (s * a0 + c * a0);
  double row0[2] = {k * c, -k * s}, row1[2] = {k * s, k * c};
  cv::Mat source = bgr;
  if (k > 1.5) {
    const double half = roi.size * 0.7072 + 2;
    const int x0 = std::max(0, static_cast<int>(std::floor(roi.center.x() - half)));
    const int y0 = std::max(0, static_cast<int>(std::floor(roi.center.y() - half)));
    const int x1 = std::min(bgr.cols, static_cast<int>(std::ceil(roi.center.x() + half)));
    const int y1 = std::min(bgr.rows, static_cast<int>(std::ceil(roi.center.y() + half)));
    if (x1 - x0 >= 2 && y1 - y0 >= 2) {
      const cv::Mat region = bgr(cv::Rect(x0, y0, x1 - x0, y1 - y0));
      const int w = std::max(1, static_cast<int>(std::lround(region.cols / k)));
      const int h = std::max(1, static_cast<int>(std::lround(region.rows / k)));
      cv::resize(region, source, cv::Size(w, h), 0, 0, cv::INTER_AREA);
      // Continuous coordinates of the reduced region: x' = (x - x0) * fx.
      const double fx = static_cast<double>(w) / region.cols;
      const double fy = static_cast<double>(h) / region.rows;
      ox = (ox - x0) * fx, oy = (oy - y0) * fy;
      row0[0] *= fx, row0[1] *= fx, row1[0] *= fy, row1[1] *= fy;
    }
  }
  const cv::Matx23d m(row0[0], row0[1], ox - 0.5, row1[0], row1[1], oy - 0.5);
  cv::Mat crop;
  cv::warpAffine(source, crop, m, cv::Size(n, n), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, border,
                 cv::Scalar(0, 0, 0));
  HR_CHECK(tensor->size() == static_cast<int64_t>(n) * n * 3, "input tensor size");
  float* out = tensor->data.data();
  for (int y = 0; y < n; ++y) {
    const uint8_t* row = crop.ptr<uint8_t>(y);
    for (int x = 0; x < n; ++x, out += 3, row += 3) {
      out[0] = row[2] / 255.f;
      out[1] = row[1] / 255.f;
      out[2] = row[0] / 255.f;
    }
  }
}

// Axis-aligned box of the landmarks, for duplicate removal.
double LandmarkBoxIou(const HandDetection& a, const HandDetection& b) {
  auto box = [](const HandDetection& d) {
    Eigen::Vector2d lo = d.points[0], hi = d.points[0];
    for (const auto& p : d.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    return std::pair(lo, hi);
  };
  const auto [alo, ahi] = box(a);
  const auto [blo, bhi] = box(b);
  const Eigen::Vector2d ilo = alo.cwiseMax(blo), ihi = ahi.cwiseMin(bhi);
  const double inter = std::max(0.0, ihi.x() - ilo.x()) * std::max(0.0, ihi.y() - ilo.y());
  const double uni = (ahi - alo).prod() + (bhi - blo).prod() - inter;
  return uni > 0 ? inter / uni : 0;
}

}  // namespace

void HandDetectorOptions::Describe(Fields& f) {
  f("palm_score_threshold", palm_score_threshold, "palm detection: minimum score, [0, 1]");
  f("palm_nms_iou", palm_nms_iou, "palm detection: weighted NMS overlap threshold (IoU)");
  f("presence_threshold", presence_threshold, "landmark model: minimum hand presence, [0, 1]");
  f("max_hands", max_hands, "palms kept per image, best first");
  f("refinement_passes", refinement_passes, "landmark passes on the ROI from the landmarks");
  f("duplicate_iou", duplicate_iou, "hands whose landmark boxes overlap more are merged");
  f("mirrored_input", mirrored_input, "images are mirrored selfies (keep MediaPipe's label)");
  f("tile_search", tile_search, "no palm in the whole image: search overlapping tiles");
  f("track_missed_views", track_missed_views,
    "photos without a palm: the landmark model where the other photos put the hand");
}

void HandDetectorOptions::Check() const {
  Require(palm_score_threshold > 0 && palm_score_threshold < 1, "keypoints2d.palm_score_threshold",
          "in (0, 1)");
  Require(palm_nms_iou > 0 && palm_nms_iou < 1, "keypoints2d.palm_nms_iou", "in (0, 1)");
  Require(presence_threshold >= 0 && presence_threshold < 1, "keypoints2d.presence_threshold",
          "in [0, 1)");
  Require(max_hands >= 1 && max_hands <= 10, "keypoints2d.max_hands", "in [1, 10]");
  Require(refinement_passes >= 0 && refinement_passes <= 5, "keypoints2d.refinement_passes",
          "in [0, 5]");
  Require(duplicate_iou > 0 && duplicate_iou <= 1, "keypoints2d.duplicate_iou", "in (0, 1]");
}

struct HandDetector::Models {
  tflite::Graph palm;
  tflite::Graph landmark;
  std::vector<std::string> handedness_labels;
  std::vector<PalmAnchor> anchors;
  int palm_regressors = 0, palm_scores = 1;  // output indices
};

HandDetector::HandDetector(const std::filesystem::path& models_dir,
                           const HandDetectorOptions& options)
    : options_(options) {
  options_.Check();
  const HandModelFiles files = LoadHandModelFiles(models_dir);
  const std::string dir = files.package_dir.string();
  models_ = std::unique_ptr<Models>(new Models{
      tflite::Graph(tflite::ParseModel(files.palm_detection, dir + "/palm_detection_full.tflite"),
                    "palm_detection_full.tflite"),
      tflite::Graph(tflite::ParseModel(files.hand_landmark, dir + "/hand_landmark_full.tflite"),
                    "hand_landmark_full.tflite"),
      files.handedness, PalmAnchors()});
  Models& m = *models_;
  auto bad = [&](const std::string& why) {
    throw Error("the MediaPipe hand models have unexpected inputs or outputs", why,
                "re-install them with scripts/setup.sh");
  };
  if (m.palm.num_inputs() != 1 || m.palm.input(0).shape != std::vector<int>{1, 192, 192, 3} ||
      m.palm.num_outputs() != 2)
    bad("palm detection: expected input 1x192x192x3 and two outputs");
  if (m.palm.output(0).size() == 2016) std::swap(m.palm_regressors, m.palm_scores);
  if (m.palm.output(m.palm_regressors).size() != 2016 * 18 ||
      m.palm.output(m.palm_scores).size() != 2016 || m.anchors.size() != 2016)
    bad("palm detection: expected 2016 x 18 regressors and 2016 scores");
  if (m.landmark.num_inputs() != 1 ||
      m.landmark.input(0).shape != std::vector<int>{1, 224, 224, 3} ||
      m.landmark.num_outputs() != 4 || m.landmark.output(0).size() != 63 ||
      m.landmark.output(1).size() != 1 || m.landmark.output(2).size() != 1)
    bad("hand landmark: expected input 1x224x224x3 and outputs 63, 1, 1, 63");
  if (m.handedness_labels.size() != 2) bad("handedness.txt does not have two labels");
}

HandDetector::~HandDetector() = default;

std::vector<PalmDetection> HandDetector::PalmsInSquare(const cv::Mat& bgr, const HandRoi& square) {
  Models& m = *models_;
  tflite::SetKernelThreads(kernel_threads_);
  CropToTensor(bgr, square, kPalmSize, cv::BORDER_CONSTANT, &m.palm.input(0));
  m.palm.Invoke();
  std::vector<PalmDetection> palms =
      WeightedNms(DecodePalms(m.palm.output(m.palm_regressors).data.data(),
                              m.palm.output(m.palm_scores).data.data(), m.anchors,
                              options_.palm_score_threshold),
                  options_.palm_nms_iou);
  // Letterbox removal: normalised square coordinates to image pixels.
  const double x0 = square.center.x() - square.size / 2;
  const double y0 = square.center.y() - square.size / 2;
  const double l = square.size;
  for (PalmDetection& p : palms) {
    p.xmin = x0 + p.xmin * l;
    p.ymin = y0 + p.ymin * l;
    p.width *= l;
    p.height *= l;
    for (auto& k : p.keypoints) k = Eigen::Vector2f(x0 + k.x() * l, y0 + k.y() * l);
  }
  return palms;
}

std::vector<std::pair<HandRoi, double>> HandDetector::DetectPalms(const cv::Mat& bgr) {
  HR_CHECK(bgr.type() == CV_8UC3 && !bgr.empty(), "Detect needs a CV_8UC3 image");
  const auto start = std::chrono::steady_clock::now();
  // Letterbox: the square of side max(W, H) centred on the image, zero border.
  HandRoi letterbox;
  letterbox.size = std::max(bgr.cols, bgr.rows);
  letterbox.center = Eigen::Vector2d(bgr.cols / 2.0, bgr.rows / 2.0);
  std::vector<PalmDetection> palms = PalmsInSquare(bgr, letterbox);
  if (palms.empty() && options_.tile_search) {
    const double side = 0.75 * std::min(bgr.cols, bgr.rows);
    auto positions = [side](int extent) {
      const int n = static_cast<int>(std::ceil((extent - side) / (0.75 * side))) + 1;
      std::vector<double> p;
      for (int i = 0; i < n; ++i)
        p.push_back(n == 1 ? extent / 2.0 : side / 2 + i * (extent - side) / (n - 1));
      return p;
    };
    for (double y : positions(bgr.rows))
      for (double x : positions(bgr.cols)) {
        HandRoi tile;
        tile.center = Eigen::Vector2d(x, y);
        tile.size = side;
        for (const PalmDetection& p : PalmsInSquare(bgr, tile)) palms.push_back(p);
      }
    palms = WeightedNms(palms, options_.palm_nms_iou);
  }
  if (static_cast<int>(palms.size()) > options_.max_hands) palms.resize(options_.max_hands);
  std::vector<std::pair<HandRoi, double>> out;
  for (const PalmDetection& p : palms) out.emplace_back(RoiFromPalm(p), p.score);
  timings_.palm_seconds += Seconds(start);
  return out;
}

HandDetection HandDetector::LandmarksInRoi(const cv::Mat& bgr, const HandRoi& roi) {
  const auto start = std::chrono::steady_clock::now();
  Models& m = *models_;
  tflite::SetKernelThreads(kernel_threads_);
  CropToTensor(bgr, roi, kLandmarkSize, cv::BORDER_REPLICATE, &m.landmark.input(0));
  m.landmark.Invoke();
  HandDetection d;
  const float* lm = m.landmark.output(0).data.data();
  for (int i = 0; i < kNumHandJoints; ++i) {
    d.points[i] = RoiToImage(roi, Eigen::Vector2d(lm[3 * i], lm[3 * i + 1]) / kLandmarkSize);
    d.z[i] = lm[3 * i + 2] / kLandmarkSize * roi.size;
    d.confidence[i] = 0;
  }
  d.presence = m.landmark.output(1).data[0];
  d.handedness_raw = m.landmark.output(2).data[0];
  // MediaPipe (binary classification): the raw output is the score of label 0 ("Left"), for a
  // mirrored image. An unmirrored photo shows the other hand.
  const bool first = d.handedness_raw > 0.5;
  const std::string& label = m.handedness_labels[first ? 0 : 1];
  const bool mp_left = label == "Left" || label == "left";
  d.handedness = mp_left == options_.mirrored_input ? Handedness::kLeft : Handedness::kRight;
  d.handedness_score = first ? d.handedness_raw : 1 - d.handedness_raw;
  d.roi = roi;
  timings_.landmark_seconds += Seconds(start);
  ++timings_.landmark_runs;
  return d;
}

std::optional<HandDetection> HandDetector::LandmarksFrom(const cv::Mat& bgr, const HandRoi& start) {
  HandDetection d = LandmarksInRoi(bgr, start);
  std::array<double, kNumHandJoints> stability;
  stability.fill(1.0);
  for (int pass = 0; pass < options_.refinement_passes; ++pass) {
    if (d.presence < options_.presence_threshold) break;
    HandDetection next = LandmarksInRoi(bgr, RoiFromLandmarks(d.points));
    const double sigma = 0.05 * next.roi.size;
    for (int i = 0; i < kNumHandJoints; ++i)
      stability[i] = std::exp(-(next.points[i] - d.points[i]).squaredNorm() / (sigma * sigma));
    d = next;
  }
  if (d.presence < options_.presence_threshold) return std::nullopt;
  for (int i = 0; i < kNumHandJoints; ++i) {
    const Eigen::Vector2d& p = d.points[i];
    const bool inside = p.x() >= 0 && p.y() >= 0 && p.x() <= bgr.cols && p.y() <= bgr.rows;
    d.confidence[i] = inside ? d.presence * stability[i] : 0;
  }
  return d;
}

std::vector<HandDetection> HandDetector::Detect(const cv::Mat& bgr) {
  std::vector<HandDetection> hands;
  for (const auto& [palm_roi, palm_score] : DetectPalms(bgr)) {
    std::optional<HandDetection> d = LandmarksFrom(bgr, palm_roi);
    if (!d) continue;
    d->palm_roi = palm_roi;
    d->palm_score = palm_score;
    hands.push_back(*d);
  }
  std::stable_sort(hands.begin(), hands.end(), [](const HandDetection& a, const HandDetection& b) {
    return a.presence > b.presence;
  });
  std::vector<HandDetection> kept;
  for (const HandDetection& h : hands) {
    bool duplicate = false;
    for (const HandDetection& k : kept) duplicate |= LandmarkBoxIou(h, k) > options_.duplicate_iou;
    if (!duplicate) kept.push_back(h);
  }
  return kept;
}

namespace {

// Runs work(detector, i) for i in [0, n) on NumThreads() threads, one detector (serial kernels)
// per thread; done(i, image, hands) serialised. The first detector is built before any thread
// starts, so that missing models fail at once.
void ForEachImage(
    const std::filesystem::path& models_dir, const HandDetectorOptions& options, int n,
    const std::function<cv::Mat(int)>& load,
    const std::function<std::vector<HandDetection>(HandDetector&, int, const cv::Mat&)>& work,
    const std::function<void(int, const cv::Mat&, const std::vector<HandDetection>&)>& done) {
  options.Check();
  std::mutex pool_mutex, done_mutex;
  std::vector<std::unique_ptr<HandDetector>> pool;
  pool.push_back(std::make_unique<HandDetector>(models_dir, options));
  ParallelFor(0, n, [&](int i) {
    std::unique_ptr<HandDetector> detector;
    {
      std::lock_guard lock(pool_mutex);
      if (!pool.empty()) {
        detector = std::move(pool.back());
        pool.pop_back();
      }
    }
    if (!detector) detector = std::make_unique<HandDetector>(models_dir, options);
    detector->SetKernelThreads(1);
    const cv::Mat image = load(i);
    const std::vector<HandDetection> hands = work(*detector, i, image);
    {
      std::lock_guard lock(done_mutex);
      done(i, image, hands);
    }
    std::lock_guard lock(pool_mutex);
    pool.push_back(std::move(detector));
  });
}

// The joints projected from other viewpoints are a guess (MediaPipe tracks from the previous
// video frame, a near viewpoint): the start ROI is this much larger than the landmarks' ROI. Of
// spread50's 4 photos without a palm the landmark model found 1 at 1x, 3 at 1.5x (the fourth
// disagreed with its start).
constexpr double kTrackedRoiMargin = 1.5;

double MedianDistance(const HandDetection& hand,
                      const std::array<Eigen::Vector2d, kNumHandJoints>& expected) {
  std::array<double, kNumHandJoints> distances;
  for (int j = 0; j < kNumHandJoints; ++j) distances[j] = (hand.points[j] - expected[j]).norm();
  std::nth_element(distances.begin(), distances.begin() + kNumHandJoints / 2, distances.end());
  return distances[kNumHandJoints / 2];
}

}  // namespace

void DetectHandsParallel(
    const std::filesystem::path& models_dir, const HandDetectorOptions& options, int num_images,
    const std::function<cv::Mat(int)>& load,
    const std::function<void(int, const cv::Mat&, const std::vector<HandDetection>&)>& done) {
  ForEachImage(
      models_dir, options, num_images, load,
      [](HandDetector& detector, int, const cv::Mat& image) { return detector.Detect(image); },
      done);
}

void TrackHandsParallel(
    const std::filesystem::path& models_dir, const HandDetectorOptions& options,
    const std::vector<TrackStart>& starts, const std::function<cv::Mat(int)>& load,
    const std::function<void(int, const cv::Mat&, const std::vector<HandDetection>&)>& done) {
  if (starts.empty()) return;
  ForEachImage(
      models_dir, options, static_cast<int>(starts.size()),
      [&](int k) { return load(starts[k].image); },
      [&](HandDetector& detector, int k, const cv::Mat& image) {
        std::vector<HandDetection> hands;
        const TrackStart& start = starts[k];
        HandRoi roi = RoiFromLandmarks(start.expected);
        roi.size *= kTrackedRoiMargin;
        std::optional<HandDetection> d = detector.LandmarksFrom(image, roi);
        const double disagreement =
            d ? MedianDistance(*d, start.expected) / HandSizePx(start.expected) : 0;
        spdlog::debug("keypoints2d: tracked into image {}: presence {:.2f}, {:.1f} % off",
                      start.image, d ? d->presence : 0.0, 100 * disagreement);
        if (d && disagreement <= Joints3dOptions{}.max_view_error) {
          d->tracked = true;
          hands.push_back(*d);
        }
        return hands;
      },
      [&](int k, const cv::Mat& image, const std::vector<HandDetection>& hands) {
        done(starts[k].image, image, hands);
      });
}

std::vector<TrackStart> TrackStartsFromOtherViews(const std::vector<JointView>& views) {
  std::vector<TrackStart> starts;
  if (std::all_of(views.begin(), views.end(), [](const JointView& v) { return !v.hands.empty(); }))
    return starts;  // nothing to track into: no triangulation
  Joints3dResult joints;
  try {
    joints = EstimateJoints3d(views, Joints3dOptions{});
  } catch (const Error&) {
    return starts;  // fewer than two views with a hand, or nothing triangulated
  }
  for (size_t v = 0; v < views.size(); ++v) {
    const JointView& view = views[v];
    if (!view.hands.empty()) continue;
    TrackStart start;
    start.image = static_cast<int>(v);
    bool usable = true;
    for (int j = 0; j < kNumHandJoints && usable; ++j) {
      const Eigen::Vector3d p = view.cam_from_world * joints.joints[j].position;
      usable = joints.joints[j].source != JointSource::kMissing && p.z() > 0;
      if (usable) start.expected[j] = ImageFromCamera(view.camera, p);
    }
    auto inside = [&](const Eigen::Vector2d& p) {
      return p.x() >= 0 && p.y() >= 0 && p.x() <= view.camera.width && p.y() <= view.camera.height;
    };
    if (usable && inside(start.expected[kWristJoint]) && inside(start.expected[DigitJoint(2, 0)]))
      starts.push_back(start);
  }
  return starts;
}

}  // namespace handrig

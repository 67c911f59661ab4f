#pragma once
// 2D hand keypoints with the MediaPipe Hands models (the keypoints2d stage), run by our own TFLite
// runtime (keypoints/tflite.h).
//
// Pipeline per image (MediaPipe's HandLandmarkTrackingCpu for a single image):
//  1. palm detection: the image letterboxed to 192x192 (zero border), RGB in [0, 1];
//     SSD anchors (4 layers, strides 8,16,16,16, aspect 1, fixed size, offset 0.5 -> 2016);
//     box and 7 keypoint decoding scaled by 192; sigmoid of the score clipped at ±100; score
//     threshold; weighted non-maximum suppression (IoU); letterbox removal.
//  2. hand ROI from each palm: rotation from palm keypoint 0 (wrist) to 2 (middle finger base)
//     so that this direction points up in the crop; box scaled 2.6, shifted -0.5 box heights
//     along the hand's up direction, squared (long side).
//  3. landmark model on the rotated 224x224 crop (replicated border): 21 points, presence,
//     handedness.
//  4. refinement (refinement_passes times): a new ROI from the landmarks (MediaPipe's
//     HandLandmarksToRect on wrist + MCP/PIP of the five fingers; rotation from the wrist to the
//     mean of the middle MCP and of the mean of index and ring MCP), scaled 2.0, shifted -0.1,
//     squared; the landmark model runs again on it.
//  (When no palm is found, step 1 is repeated on overlapping tiles, see tile_search.)
//  Photos in which no palm is found at all then get MediaPipe's tracking, across photos instead
//  of video frames (track_missed_views): the hand's joints, triangulated from the other photos,
//  are projected into the photo, and steps 3-4 run on the ROI of the projected joints
//  (TrackStartsFromOtherViews, TrackHandsParallel). A palm is hard to see from low on the
//  hand's side or from behind the wrist; the landmark model often still finds the hand there.
//  Hands whose final presence is below presence_threshold are dropped; of two hands whose
//  landmark boxes overlap by more than duplicate_iou the one with the lower presence is dropped.
//
// Frames and units: pixels of the given image, x right, y down, the top-left pixel's centre at
// (0.5, 0.5) (geometry/camera.h). Rotations in radians; ROI rotation r maps crop axes to image
// axes by [cos r, -sin r; sin r, cos r] (y down), so r = 0 is a hand pointing up, r = pi/2 one
// pointing right (+x).
//
// Handedness: the landmark model was trained on mirrored (selfie) images, so MediaPipe's label
// is the opposite of the real hand for an unmirrored photo. With mirrored_input = false (a
// rear phone camera, the default) the label is swapped back: "right" is the person's right hand.
//
// Per-point confidence (HandObservation::confidence), in [0, 1]:
//   presence × stability × in-frame,
// stability = exp(-(d / (0.05 roi size))²) with d the distance between the point of the last
// two landmark passes (1 without refinement), in-frame = 0 for a point outside the image (the
// model extrapolates it), else 1. The full landmark model has no per-point visibility output.
#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "handrig/core/options.h"
#include "handrig/keypoints/joints3d.h"

namespace handrig {

struct HandDetectorOptions {
  double palm_score_threshold = 0.5;  // palm detection: minimum sigmoid score
  double palm_nms_iou = 0.3;          // palm detection: weighted NMS overlap (IoU) threshold
  double presence_threshold = 0.5;    // landmark model: minimum hand presence to keep a hand
  int max_hands = 2;                  // palms kept after NMS (highest scores first)
  int refinement_passes = 1;          // landmark passes on the ROI from the previous landmarks
  double duplicate_iou = 0.5;         // hands whose landmark boxes overlap more are merged
  bool mirrored_input = false;        // true: selfie images (keep MediaPipe's handedness label)
  // When the whole (letterboxed) image yields no palm, search again in overlapping square tiles
  // of 0.75 x the short side: the 192 px palm input loses hands that fill less than ~1/5 of a
  // photo (measured on the synthetic captures at 1600x1200).
  bool tile_search = true;
  bool track_missed_views = true;  // photos without a palm: search where the others put the hand

  void Describe(Fields& f);
  void Check() const;  // throws InputError naming keypoints2d.<option>
};

// A rotated square region of the image.
struct HandRoi {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // px
  double size = 0;                                   // side, px
  double rotation = 0;                               // rad, see the header comment
};

struct HandDetection : HandObservation {
  // points, confidence, presence, handedness, handedness_score: see HandObservation and the
  // header comment. presence is the landmark model's (sigmoid) hand presence of the last pass.
  std::array<double, kNumHandJoints> z{};  // MediaPipe's relative depth, px (smaller = nearer),
                                           // about zero at the wrist
  HandRoi roi;                             // the ROI of the last landmark pass
  HandRoi palm_roi;                        // the ROI from the palm detection
  double palm_score = 0;                   // palm detection score, [0, 1]
  double handedness_raw = 0;  // the model's raw handedness output (MediaPipe: score of "Left")
  bool tracked = false;       // found from the other photos' hand (no palm here; palm fields 0)
};

struct PalmDetection;

struct HandDetectorTimings {
  double palm_seconds = 0, landmark_seconds = 0;
  int landmark_runs = 0;
};

class HandDetector {
 public:
  // Reads the models from `models_dir` (see keypoints/models.h: the folder holding
  // node_modules/@mediapipe/hands). Throws Error (hint: scripts/setup.sh) when they are missing.
  HandDetector(const std::filesystem::path& models_dir, const HandDetectorOptions& options);
  ~HandDetector();
  HandDetector(const HandDetector&) = delete;
  HandDetector& operator=(const HandDetector&) = delete;

  // Hands in a CV_8UC3 BGR image (display orientation), best presence first. Not thread-safe
  // (the kernels use ParallelFor inside).
  std::vector<HandDetection> Detect(const cv::Mat& bgr_image);

  // The palm stage alone: the ROIs from palm detections (after NMS and max_hands), with scores.
  std::vector<std::pair<HandRoi, double>> DetectPalms(const cv::Mat& bgr_image);

  // Landmarks on a given ROI (one pass, no refinement); presence etc. filled, palm fields zero.
  HandDetection LandmarksInRoi(const cv::Mat& bgr_image, const HandRoi& roi);

  // Steps 3-4 from `start`: the landmark model on it, then refinement_passes times on the ROI of
  // the landmarks; per-point confidence as in the header comment. nullopt when the presence falls
  // below presence_threshold. Palm fields zero.
  std::optional<HandDetection> LandmarksFrom(const cv::Mat& bgr_image, const HandRoi& start);

  // Threads of the model kernels: 0 = ParallelFor over NumThreads() (default), 1 = serial (use
  // when running one detector per thread, see DetectHandsParallel).
  void SetKernelThreads(int n) { kernel_threads_ = n; }

  const HandDetectorTimings& timings() const { return timings_; }
  const HandDetectorOptions& options() const { return options_; }

 private:
  struct Models;
  // Palm detections (after NMS) in the square `square` of the image, in image pixels.
  std::vector<PalmDetection> PalmsInSquare(const cv::Mat& bgr, const HandRoi& square);

  std::unique_ptr<Models> models_;
  HandDetectorOptions options_;
  HandDetectorTimings timings_;
  int kernel_threads_ = 0;
};

// Detects hands in `num_images` images, one image per thread on NumThreads() threads, each
// thread with its own HandDetector (serial kernels): on 2+ cores this is faster than splitting
// each op, and it scales with the cores. `load(i)` returns image i (CV_8UC3 BGR, display
// orientation; called from the worker threads, so it must be thread-safe); `done(i, image,
// hands)` is called once per image, serialised (never two at once), in completion order.
// Exceptions from load, done or the detector are rethrown after the workers stop.
void DetectHandsParallel(
    const std::filesystem::path& models_dir, const HandDetectorOptions& options, int num_images,
    const std::function<cv::Mat(int)>& load,
    const std::function<void(int, const cv::Mat&, const std::vector<HandDetection>&)>& done);

// Where the other photos put the hand in a photo without one: the 21 joints projected (px).
struct TrackStart {
  int image = 0;  // index of the image
  std::array<Eigen::Vector2d, kNumHandJoints> expected;
};

// For each view without a hand, the hand's 21 joints triangulated from the views with a hand
// (EstimateJoints3d with its default options, without depth) and projected into it. None for
// views in which a joint is missing or behind the camera or the wrist or middle MCP falls
// outside the image, and none at all when the joints cannot be triangulated (fewer than two
// views with a hand). TrackStart::image indexes `views`.
std::vector<TrackStart> TrackStartsFromOtherViews(const std::vector<JointView>& views);

// MediaPipe's tracking across photos: for each start, LandmarksFrom on its image from
// RoiFromLandmarks(expected) enlarged 1.5x (the projection is a guess), kept when its landmarks
// agree with `expected` (median distance at most Joints3dOptions{}.max_view_error of the expected
// hand's box diagonal, the limit at which keypoints3d drops a view) and marked `tracked`.
// done(start.image, image, hands) as in DetectHandsParallel (hands empty when nothing was kept).
void TrackHandsParallel(
    const std::filesystem::path& models_dir, const HandDetectorOptions& options,
    const std::vector<TrackStart>& starts, const std::function<cv::Mat(int)>& load,
    const std::function<void(int, const cv::Mat&, const std::vector<HandDetection>&)>& done);

// ---- Pieces of the pipeline, exposed for tests ----------------------------------------------

struct PalmAnchor {
  float x = 0, y = 0;  // centre, normalised [0, 1] in the 192 input
};
// MediaPipe's SSD anchors of palm_detection_full (2016, in the model's output order).
std::vector<PalmAnchor> PalmAnchors();

struct PalmDetection {
  PalmDetection() { keypoints.fill(Eigen::Vector2f::Zero()); }
  // Box and keypoints normalised to the model input [0, 1] (or, after letterbox removal, to the
  // image), x right, y down.
  float xmin = 0, ymin = 0, width = 0, height = 0;
  std::array<Eigen::Vector2f, 7> keypoints;
  float score = 0;
};

// Decodes the raw outputs (2016 x 18 regressors, 2016 scores) into detections above `threshold`.
std::vector<PalmDetection> DecodePalms(const float* regressors, const float* scores,
                                       const std::vector<PalmAnchor>& anchors, double threshold);
double Iou(const PalmDetection& a, const PalmDetection& b);
// MediaPipe's weighted NMS: highest score first; it and everything overlapping it by more than
// `iou` are averaged (weighted by score) into one detection with the highest score.
std::vector<PalmDetection> WeightedNms(std::vector<PalmDetection> detections, double iou);

// ROI from a palm detection in image pixels (box and keypoints already in image pixels).
HandRoi RoiFromPalm(const PalmDetection& palm_px);
// ROI from 21 landmarks in pixels (HandLandmarksToRect + scale 2, shift -0.1, square).
HandRoi RoiFromLandmarks(const std::array<Eigen::Vector2d, kNumHandJoints>& points);
// Image point (px) of a crop point normalised to [0, 1] x [0, 1].
Eigen::Vector2d RoiToImage(const HandRoi& roi, const Eigen::Vector2d& normalised);

// The box (image pixels) around a hand's 21 landmarks and the stub of forearm beyond its wrist:
// the wrist landmark moved on, away from the middle finger's MCP, by forearm_share of the
// distance between the two. For the regions that must hold the whole hand up to a wrist cut
// (mvs.roi = hand).
cv::Rect HandAndWristBox(const HandDetection& hand, double forearm_share);

// ---- keypoints/2d.json and overlays ----------------------------------------------------------

struct ImageHands {
  std::string name;  // image name (file name under dense/images)
  int width = 0, height = 0;
  std::vector<HandDetection> hands;
};

// {"format": "handrig.keypoints2d", "version": 1, "pixel_convention": ..., "joint_names": [...],
//  "images": [{"name", "width", "height", "hands": [{"points": [[x, y] x21], "confidence",
//  "z", "presence", "handedness", "handedness_score", "handedness_raw", "palm_score",
//  "roi": {"center", "size", "rotation"}, "palm_roi": {...}, "tracked"}]}]}
nlohmann::json ToJson(const std::vector<ImageHands>& images);
// Throws Error when the JSON is not such a document.
std::vector<ImageHands> ImageHandsFromJson(const nlohmann::json& json);

// A copy of `bgr_image` with each hand's skeleton, points (colour by confidence), ROI square and
// a "right 0.98" label drawn on it.
cv::Mat DrawOverlay(const cv::Mat& bgr_image, const std::vector<HandDetection>& hands);

}  // namespace handrig

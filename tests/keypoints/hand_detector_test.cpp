#include "handrig/keypoints/hand_detector.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <opencv2/imgproc.hpp>

#include "handrig/core/error.h"
#include "handrig/core/threads.h"
#include "synth_capture.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;
const fs::path kModels = fs::path(HANDRIG_SOURCE_DIR) / "models";
const fs::path kHand24 = fs::path(HANDRIG_SOURCE_DIR) / "samples" / "hand24";
constexpr double kPi = 3.14159265358979323846;

HandDetector& Detector() {
  static HandDetector detector(kModels, HandDetectorOptions{});
  return detector;
}

double MedianError(const HandDetection& d, const testing::GtView& v) {
  std::vector<double> e;
  for (int i = 0; i < kNumHandJoints; ++i) e.push_back((d.points[i] - v.joints[i]).norm());
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2];
}

TEST(HandDetectorOptions, DefaultsPassAndBadValuesAreNamed) {
  HandDetectorOptions o;
  EXPECT_NO_THROW(o.Check());
  EXPECT_EQ(FieldsOf(o).size(), 9u);
  o.max_hands = 0;
  try {
    o.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("keypoints2d.max_hands"), std::string::npos);
  }
}

TEST(PalmAnchors, MediaPipeLayout) {
  const std::vector<PalmAnchor> a = PalmAnchors();
  ASSERT_EQ(a.size(), 2016u);  // 24*24*2 + 12*12*6
  EXPECT_FLOAT_EQ(a[0].x, 0.5f / 24);
  EXPECT_FLOAT_EQ(a[1].x, 0.5f / 24);  // two anchors per cell at stride 8
  EXPECT_FLOAT_EQ(a[2].x, 1.5f / 24);
  EXPECT_FLOAT_EQ(a[48].y, 1.5f / 24);  // second row
  EXPECT_FLOAT_EQ(a[1152].x, 0.5f / 12);
  EXPECT_FLOAT_EQ(a[1157].x, 0.5f / 12);  // six anchors per cell at stride 16
  EXPECT_FLOAT_EQ(a[1158].x, 1.5f / 12);
  EXPECT_FLOAT_EQ(a[2015].y, 11.5f / 12);
}

TEST(DecodePalms, ScalesBy192AroundTheAnchorAndThresholds) {
  const std::vector<PalmAnchor> anchors = {{0.25f, 0.5f}, {0.75f, 0.75f}};
  std::vector<float> reg(2 * 18, 0.f);
  reg[0] = 19.2f, reg[1] = -9.6f, reg[2] = 38.4f, reg[3] = 19.2f;  // +0.1, -0.05, 0.2 x 0.1
  reg[4 + 2 * 2] = 96.f;                                           // keypoint 2: x + 0.5
  const float scores[] = {2.f, -1.f};                              // sigmoid 0.88, 0.27
  const std::vector<PalmDetection> d = DecodePalms(reg.data(), scores, anchors, 0.5);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].xmin, 0.35 - 0.1, 1e-6);
  EXPECT_NEAR(d[0].ymin, 0.45 - 0.05, 1e-6);
  EXPECT_NEAR(d[0].width, 0.2, 1e-6);
  EXPECT_NEAR(d[0].height, 0.1, 1e-6);
  EXPECT_NEAR(d[0].keypoints[2].x(), 0.75, 1e-6);
  EXPECT_NEAR(d[0].keypoints[0].y(), 0.5, 1e-6);
  EXPECT_NEAR(d[0].score, 1 / (1 + std::exp(-2.0)), 1e-6);
  const float clipped[] = {1000.f, 0.f};  // clipped at 100 before the sigmoid: no overflow
  EXPECT_EQ(DecodePalms(reg.data(), clipped, anchors, 0.9).size(), 1u);
}

TEST(WeightedNms, AveragesOverlapsByScoreAndKeepsSeparateBoxes) {
  PalmDetection a, b, c;
  a.xmin = 0, a.ymin = 0, a.width = 1, a.height = 1, a.score = 0.9f;
  b = a, b.xmin = 0.1f, b.score = 0.3f;  // IoU 0.9/1.1 with a
  c = a, c.xmin = 5, c.score = 0.6f;     // disjoint
  a.keypoints[0] = {0, 0}, b.keypoints[0] = {1, 1};
  const std::vector<PalmDetection> out = WeightedNms({b, c, a}, 0.3);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FLOAT_EQ(out[0].score, 0.9f);
  EXPECT_NEAR(out[0].xmin, 0.1 * 0.3 / 1.2, 1e-6);
  EXPECT_NEAR(out[0].keypoints[0].x(), 0.3 / 1.2, 1e-6);
  EXPECT_NEAR(out[0].width, 1.0, 1e-6);
  EXPECT_FLOAT_EQ(out[1].xmin, 5.f);
}

TEST(HandRoi, FromPalmRotatesShiftsTowardTheFingersAndScales) {
  PalmDetection p;
  p.xmin = 75, p.ymin = 125, p.width = 50, p.height = 50;    // centre (100, 150)
  p.keypoints[0] = {100, 200}, p.keypoints[2] = {100, 100};  // fingers up
  HandRoi r = RoiFromPalm(p);
  EXPECT_NEAR(r.rotation, 0, 1e-9);
  EXPECT_NEAR(r.center.x(), 100, 1e-9);
  EXPECT_NEAR(r.center.y(), 125, 1e-9);  // 0.5 box heights toward the fingers
  EXPECT_NEAR(r.size, 130, 1e-9);
  p.keypoints[0] = {75, 150}, p.keypoints[2] = {125, 150};  // fingers toward +x
  r = RoiFromPalm(p);
  EXPECT_NEAR(r.rotation, kPi / 2, 1e-6);
  EXPECT_NEAR(r.center.x(), 125, 1e-5);
  EXPECT_NEAR(r.center.y(), 150, 1e-5);
  // The crop's top edge centre lies on the fingers' side.
  EXPECT_GT(RoiToImage(r, {0.5, 0}).x(), 150);
  EXPECT_NEAR(RoiToImage(r, {0.5, 0.5}).x(), 125, 1e-9);
}

TEST(HandRoi, FromLandmarksOfAnUprightHand) {
  std::array<Eigen::Vector2d, kNumHandJoints> pts;
  for (int i = 0; i < kNumHandJoints; ++i)
    pts[i] = {100 + 10.0 * ((i - 1) / 4), 100.0 - 5 * (i % 4)};
  pts[0] = {120, 200};
  pts[5] = {110, 150}, pts[9] = {120, 150}, pts[13] = {130, 150};
  const HandRoi r = RoiFromLandmarks(pts);
  EXPECT_NEAR(r.rotation, 0, 1e-9);  // wrist straight below the MCPs
  // Subset box: x 100..140 (pinky 17/18 at 140), y 85..200 -> centre (120, 142.5), 40 x 115;
  // doubled, squared, shifted up by 0.1 of its height.
  EXPECT_NEAR(r.size, 2 * 115, 1e-9);
  EXPECT_NEAR(r.center.x(), 120, 1e-9);
  EXPECT_NEAR(r.center.y(), 142.5 - 0.1 * 115, 1e-9);
}

TEST(HandAndWristBox, ReachesBeyondTheWristAwayFromTheFingers) {
  HandDetection hand;
  for (int i = 0; i < kNumHandJoints; ++i)  // fingers up, x 100..140, y 20..150
    hand.points[i] = {100 + 10.0 * ((i - 1) / 4), 150.0 - 40 * ((i - 1) % 4)};
  hand.points[kWristJoint] = {120, 200};
  hand.points[DigitJoint(2, 0)] = {120, 150};  // middle MCP 50 px above the wrist
  const cv::Rect box = HandAndWristBox(hand, 0.5);
  EXPECT_EQ(box.y, 30);                // the highest fingertip row
  EXPECT_EQ(box.y + box.height, 226);  // wrist 200 + 0.5 x 50, inclusive pixel rows
  EXPECT_EQ(box.x, 100);
  hand.points[kWristJoint] = {80, 150};  // fingers toward +x: the stub reaches left, to x = 60
  EXPECT_EQ(HandAndWristBox(hand, 0.5).x, 60);
}

TEST(HandDetector, MissingModelsSayToRunSetup) {
  try {
    HandDetector d("/nonexistent", HandDetectorOptions{});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(e.hint().find("scripts/setup.sh"), std::string::npos);
  }
}

// The real models on views of the sample capture (right hand, spread pose, 1024x768): every
// fully visible hand is found; the median over views of the per-view median point error is at
// most 4 % of the ground-truth hand box diagonal (no view above 8 %); the handedness is right in
// the majority of views and in every view where the model is confident.
TEST(HandDetector, FindsTheSampleHandWithAccurateKeypoints) {
  const testing::GtCapture capture = testing::LoadGtCapture(kHand24);
  std::vector<double> errors;
  int correct_hand = 0;
  for (size_t k = 0; k < capture.views.size() && errors.size() < 6; k += 4) {
    const testing::GtView& v = capture.views[k];
    if (!v.all_in_frame) continue;
    const cv::Mat image = testing::ReadDisplayImage(v.path);
    ASSERT_EQ(image.cols, v.width);
    const std::vector<HandDetection> hands = Detector().Detect(image);
    ASSERT_GE(hands.size(), 1u) << v.name;
    const HandDetection& h = hands[0];
    const double rel = MedianError(h, v) / v.BoxDiagonal();
    std::printf("  %s: %zu hand(s), presence %.3f, %s %.2f, median error %.1f%% of %.0f px\n",
                v.name.c_str(), hands.size(), h.presence, EnumToString(h.handedness).c_str(),
                h.handedness_score, 100 * rel, v.BoxDiagonal());
    errors.push_back(rel);
    EXPECT_LE(rel, 0.08) << v.name;
    EXPECT_GT(h.presence, 0.5);
    correct_hand += h.handedness == capture.hand;
    if (h.handedness_score > 0.8) {
      EXPECT_EQ(h.handedness, capture.hand) << v.name;
    }
    for (double c : h.confidence) EXPECT_TRUE(c >= 0 && c <= 1);
  }
  ASSERT_GE(errors.size(), 4u);
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  EXPECT_LE(errors[errors.size() / 2], 0.04);
  EXPECT_GT(2 * correct_hand, static_cast<int>(errors.size()));
}

// A right hand mirrored left-right is a left hand: the unmirrored (rear camera) convention must
// call the flipped views "left", and mirrored_input = true must call them "right".
TEST(HandDetector, HandednessOfMirroredViewsIsLeft) {
  const testing::GtCapture capture = testing::LoadGtCapture(kHand24);
  ASSERT_EQ(capture.hand, Handedness::kRight);
  HandDetectorOptions selfie;
  selfie.mirrored_input = true;
  HandDetector selfie_detector(kModels, selfie);
  int left = 0, selfie_right = 0, n = 0;
  for (const char* name : {"view_012.jpg", "view_016.jpg", "view_020.jpg"}) {
    cv::Mat image = testing::ReadDisplayImage(kHand24 / "images" / name), flipped;
    cv::flip(image, flipped, 1);
    const std::vector<HandDetection> hands = Detector().Detect(flipped);
    ASSERT_FALSE(hands.empty()) << name;
    ++n;
    left += hands[0].handedness == Handedness::kLeft;
    const std::vector<HandDetection> as_selfie = selfie_detector.Detect(flipped);
    ASSERT_FALSE(as_selfie.empty());
    selfie_right += as_selfie[0].handedness == Handedness::kRight;
  }
  EXPECT_EQ(left, n);
  EXPECT_EQ(selfie_right, n);
}

TEST(HandDetector, ParallelDetectionEqualsSequential) {
  std::vector<cv::Mat> images;
  for (const char* name : {"view_013.jpg", "view_019.jpg", "view_022.jpg"})
    images.push_back(testing::ReadDisplayImage(kHand24 / "images" / name));
  std::vector<std::vector<HandDetection>> parallel(images.size());
  SetNumThreads(2);
  DetectHandsParallel(
      kModels, HandDetectorOptions{}, static_cast<int>(images.size()),
      [&](int i) { return images[i]; },
      [&](int i, const cv::Mat&, const std::vector<HandDetection>& h) { parallel[i] = h; });
  for (size_t i = 0; i < images.size(); ++i) {
    const std::vector<HandDetection> sequential = Detector().Detect(images[i]);
    ASSERT_EQ(parallel[i].size(), sequential.size());
    ASSERT_FALSE(sequential.empty());
    for (int j = 0; j < kNumHandJoints; ++j)
      EXPECT_NEAR((parallel[i][0].points[j] - sequential[0].points[j]).norm(), 0, 1e-3);
  }
}

// The sample's views 3 and 9 look at the hand from low on its side: the palm detector finds no
// palm there. Started where the other photos put the hand (here its GT joints, as keypoints2d
// projects the joints triangulated from the other views), the landmark model finds it in view 9,
// 8.5 % of the box diagonal off (views with a palm: at most 8 %, median 4 %). In view 3 it finds a
// confident but wrong hand (presence 0.72, 24 % off), which disagrees with the start and is
// dropped.
TEST(HandDetector, TracksTheHandIntoViewsWithoutAPalm) {
  const testing::GtCapture capture = testing::LoadGtCapture(kHand24);
  std::vector<TrackStart> starts;
  std::vector<const testing::GtView*> views;
  for (const testing::GtView& v : capture.views) {
    if (v.name != "view_003.jpg" && v.name != "view_009.jpg") continue;
    ASSERT_TRUE(Detector().Detect(testing::ReadDisplayImage(v.path)).empty()) << v.name;
    starts.push_back({static_cast<int>(views.size()), v.joints});
    views.push_back(&v);
  }
  ASSERT_EQ(starts.size(), 2u);
  std::map<std::string, std::vector<HandDetection>> found;
  TrackHandsParallel(
      kModels, HandDetectorOptions{}, starts,
      [&](int i) { return testing::ReadDisplayImage(views[i]->path); },
      [&](int i, const cv::Mat&, const std::vector<HandDetection>& hands) {
        found[views[i]->name] = hands;
      });
  ASSERT_EQ(found.size(), 2u);
  EXPECT_TRUE(found["view_003.jpg"].empty());
  ASSERT_EQ(found["view_009.jpg"].size(), 1u);
  const HandDetection& hand = found["view_009.jpg"][0];
  const double rel = MedianError(hand, *views[1]) / views[1]->BoxDiagonal();
  std::printf("  view_009.jpg: tracked, presence %.2f, median error %.1f%%\n", hand.presence,
              100 * rel);
  EXPECT_TRUE(hand.tracked);
  EXPECT_EQ(hand.palm_score, 0);
  EXPECT_GT(hand.presence, 0.5);
  EXPECT_LE(rel, 0.10);
}

// A start far from where the hand is (the other photos' hand misplaced by half the image) finds
// no hand that agrees with it, so nothing is kept.
TEST(HandDetector, TrackingKeepsNoHandAwayFromItsStart) {
  const testing::GtCapture capture = testing::LoadGtCapture(kHand24);
  const testing::GtView& v = capture.views[3];
  ASSERT_EQ(v.name, "view_003.jpg");
  TrackStart start{0, v.joints};
  for (Eigen::Vector2d& p : start.expected) p.x() += (p.x() < v.width / 2 ? 0.45 : -0.45) * v.width;
  int calls = 0;
  TrackHandsParallel(
      kModels, HandDetectorOptions{}, {start},
      [&](int) { return testing::ReadDisplayImage(v.path); },
      [&](int, const cv::Mat&, const std::vector<HandDetection>& hands) {
        ++calls;
        EXPECT_TRUE(hands.empty());
      });
  EXPECT_EQ(calls, 1);
}

TEST(Keypoints2dJson, RoundTripsAndRejectsOtherDocuments) {
  HandDetection h;
  for (int i = 0; i < kNumHandJoints; ++i) {
    h.points[i] = {10.5 + i, 20.25 - i};
    h.confidence[i] = i / 21.0;
    h.z[i] = -i;
  }
  h.presence = 0.9, h.handedness = Handedness::kLeft, h.handedness_score = 0.8;
  h.handedness_raw = 0.2, h.palm_score = 0.7;
  h.roi.center = {100, 200}, h.roi.size = 300, h.roi.rotation = 0.5;
  const std::vector<ImageHands> images = {{"a.jpg", 1024, 768, {h}}, {"b.jpg", 1024, 768, {}}};
  const std::vector<ImageHands> back =
      ImageHandsFromJson(nlohmann::json::parse(ToJson(images).dump()));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].name, "a.jpg");
  EXPECT_TRUE(back[1].hands.empty());
  ASSERT_EQ(back[0].hands.size(), 1u);
  const HandDetection& g = back[0].hands[0];
  EXPECT_EQ(g.handedness, Handedness::kLeft);
  EXPECT_DOUBLE_EQ(g.points[7].y(), 13.25);
  EXPECT_DOUBLE_EQ(g.confidence[20], 20 / 21.0);
  EXPECT_DOUBLE_EQ(g.roi.rotation, 0.5);
  EXPECT_DOUBLE_EQ(g.palm_score, 0.7);
  EXPECT_THROW(ImageHandsFromJson(nlohmann::json{{"format", "other"}}), Error);
  EXPECT_THROW(ImageHandsFromJson(nlohmann::json::parse("[1, 2]")), Error);
  // The overlay draws on a copy.
  const cv::Mat image(768, 1024, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat overlay = DrawOverlay(image, {h});
  EXPECT_EQ(cv::countNonZero(image.reshape(1)), 0);
  EXPECT_GT(cv::countNonZero(overlay.reshape(1)), 100);
}

TEST(HandDetector, NoHandInAPlainOrTexturedImage) {
  cv::Mat blank(768, 1024, CV_8UC3, cv::Scalar(180, 170, 160));
  EXPECT_TRUE(Detector().Detect(blank).empty());
  cv::Mat noise(768, 1024, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3);
  EXPECT_TRUE(Detector().Detect(noise).empty());
}

}  // namespace
}  // namespace handrig

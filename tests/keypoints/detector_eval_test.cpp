// Measurement run (not part of ctest's pass/fail): the detector on whole synthetic captures.
//   HANDRIG_KEYPOINTS_EVAL=capture1:capture2 [HANDRIG_KEYPOINTS_OVERLAYS=dir]
//     build/test_keypoints --gtest_also_run_disabled_tests --gtest_filter='*DISABLED_Eval*'
// prints per capture: detection rate on the views where every GT joint is in frame, the median
// (over views) of the per-view median point error in % of the GT joint box diagonal, the
// handedness accuracy and the seconds per view.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <sstream>

#include "handrig/core/threads.h"
#include "handrig/io/image.h"
#include "handrig/keypoints/hand_detector.h"
#include "handrig/keypoints/models.h"
#include "handrig/keypoints/tflite.h"
#include "synth_capture.h"

namespace handrig {
namespace {

namespace fs = std::filesystem;

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(KeypointsEval, DISABLED_EvalCaptures) {
  const char* list = std::getenv("HANDRIG_KEYPOINTS_EVAL");
  ASSERT_NE(list, nullptr) << "set HANDRIG_KEYPOINTS_EVAL";
  const char* overlays = std::getenv("HANDRIG_KEYPOINTS_OVERLAYS");
  SetNumThreads(2);
  HandDetectorOptions options;
  if (const char* r = std::getenv("HANDRIG_KEYPOINTS_REFINE"))
    options.refinement_passes = std::atoi(r);
  HandDetector detector(fs::path(HANDRIG_SOURCE_DIR) / "models", options);
  if (std::getenv("HANDRIG_KEYPOINTS_SERIAL")) detector.SetKernelThreads(1);
  std::stringstream dirs(list);
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const testing::GtCapture capture = testing::LoadGtCapture(dir);
    int visible = 0, detected = 0, palm_found = 0, hand_correct = 0, extra = 0;
    std::vector<double> errors;
    std::array<std::vector<double>, kNumHandJoints> joint_errors;
    std::vector<double> confident_errors, doubtful_errors;  // per point, by confidence >= 0.5
    double seconds = 0;
    for (const testing::GtView& v : capture.views) {
      const cv::Mat image = testing::ReadDisplayImage(v.path);
      const auto t0 = std::chrono::steady_clock::now();
      const std::vector<HandDetection> hands = detector.Detect(image);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (overlays) {
        fs::create_directories(fs::path(overlays) / fs::path(dir).filename());
        WriteJpeg(fs::path(overlays) / fs::path(dir).filename() / v.name, DrawOverlay(image, hands),
                  85);
      }
      if (!v.all_in_frame) continue;
      ++visible;
      palm_found += !detector.DetectPalms(image).empty();
      if (hands.empty()) {
        std::printf("    %s: no hand (diag %.0f px)\n", v.name.c_str(), v.BoxDiagonal());
        continue;
      }
      ++detected;
      extra += hands.size() > 1;
      std::vector<double> e;
      for (int i = 0; i < kNumHandJoints; ++i)
        e.push_back((hands[0].points[i] - v.joints[i]).norm());
      const double rel = Median(e) / v.BoxDiagonal();
      for (int i = 0; i < kNumHandJoints; ++i) {
        joint_errors[i].push_back(100 * e[i] / v.BoxDiagonal());
        (hands[0].confidence[i] >= 0.5 ? confident_errors : doubtful_errors)
            .push_back(100 * e[i] / v.BoxDiagonal());
      }
      errors.push_back(100 * rel);
      hand_correct += hands[0].handedness == capture.hand;
      std::printf("    %s: %.1f%% of %.0f px, presence %.2f, %s %.2f\n", v.name.c_str(), 100 * rel,
                  v.BoxDiagonal(), hands[0].presence, EnumToString(hands[0].handedness).c_str(),
                  hands[0].handedness_score);
    }
    std::vector<double> diags;
    for (const auto& v : capture.views) diags.push_back(v.BoxDiagonal());
    std::printf(
        "%s (%s hand, %s, %zu views, GT box diag median %.0f px): fully visible %d, detected %d "
        "(%.1f%%), palm found %d, median error %.2f%% (p90 %.2f%%), handedness %d/%d, %d views "
        "with >1 hand, %.3f s/view\n",
        dir.c_str(), EnumToString(capture.hand).c_str(), capture.pose.c_str(),
        capture.views.size(), Median(diags), visible, detected, 100.0 * detected / std::max(visible, 1),
        palm_found, Median(errors),
        errors.empty() ? NAN : [&] { auto s = errors; std::sort(s.begin(), s.end()); return s[s.size() * 9 / 10]; }(),
        hand_correct, detected, extra, seconds / capture.views.size());
    {  // Throughput of the stage's way: one image per thread, NumThreads() = 2 detectors.
      std::vector<cv::Mat> images;
      for (const testing::GtView& v : capture.views)
        images.push_back(testing::ReadDisplayImage(v.path));
      const auto t0 = std::chrono::steady_clock::now();
      int found = 0;
      DetectHandsParallel(
          fs::path(HANDRIG_SOURCE_DIR) / "models", options, static_cast<int>(images.size()),
          [&](int i) { return images[i]; },
          [&](int, const cv::Mat&, const std::vector<HandDetection>& h) { found += !h.empty(); });
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf(
          "  DetectHandsParallel on 2 threads: %.3f s/view (incl. building 2 detectors), %d with a "
          "hand\n",
          s / images.size(), found);
    }
    std::printf("  points with confidence >= 0.5: %zu, median error %.2f%%; below: %zu, %.2f%%\n",
                confident_errors.size(), Median(confident_errors), doubtful_errors.size(),
                Median(doubtful_errors));
    std::printf("  per-joint median error %%:");
    for (int i = 0; i < kNumHandJoints; ++i)
      std::printf(" %s %.1f", HandJointName(i), Median(joint_errors[i]));
    std::printf("\n");
    const HandDetectorTimings& t = detector.timings();
    std::printf("  cumulative: palm %.2f s, landmark %.2f s over %d runs\n", t.palm_seconds,
                t.landmark_seconds, t.landmark_runs);
  }
}

}  // namespace
}  // namespace handrig

namespace handrig {
namespace {

// CPU seconds per Invoke of each model on one thread (less sensitive to a loaded machine than
// wall time): --gtest_also_run_disabled_tests --gtest_filter='*DISABLED_ModelCpu*'
TEST(KeypointsEval, DISABLED_ModelCpuSeconds) {
  SetNumThreads(1);
  const HandModelFiles files = LoadHandModelFiles(fs::path(HANDRIG_SOURCE_DIR) / "models");
  for (const auto& [name, bytes] :
       {std::pair<std::string, const std::string*>{"palm", &files.palm_detection},
        {"landmark", &files.hand_landmark}}) {
    tflite::Graph g(tflite::ParseModel(*bytes), name);
    const std::clock_t c0 = std::clock();
    for (int i = 0; i < 5; ++i) g.Invoke();
    std::printf("%s: %.3f CPU s per invoke\n", name.c_str(),
                double(std::clock() - c0) / CLOCKS_PER_SEC / 5);
  }
}

}  // namespace
}  // namespace handrig

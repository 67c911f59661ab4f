// Every module linked into one program: the hand's side is one enum, and the synthetic ground
// truth names the side whose geometry it built (an earlier copy of the enum with another order
// made the linked program write "left" for a right hand).
#include <gtest/gtest.h>

#include "handrig/core/hand_joints.h"
#include "handrig/keypoints/joints3d.h"
#include "handrig/rig/skeleton.h"
#include "handrig/synth/capture.h"
#include "handrig/synth/hand_model.h"

namespace handrig {
namespace {

TEST(HandSide, GroundTruthLabelNamesTheBuiltGeometry) {
  for (Handedness side : {Handedness::kLeft, Handedness::kRight}) {
    HandOptions options;
    options.side = side;
    options.voxel_mm = 2.0;  // coarse: only the joints matter here
    const nlohmann::json json = JointsToJson(BuildHand(options));
    Handedness parsed = Handedness::kRight;
    ASSERT_TRUE(EnumFromString(json.at("hand").get<std::string>(), &parsed));
    EXPECT_EQ(parsed, side);
    // The frame: a right hand's thumb toward -x, a left hand's toward +x.
    const double thumb_tip_x = json["joints"][DigitJoint(0, 3)]["position"][0].get<double>();
    EXPECT_EQ(thumb_tip_x > 0, side == Handedness::kLeft) << json["hand"];
  }
}

}  // namespace
}  // namespace handrig

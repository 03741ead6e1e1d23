#include "camera_node/tools/evaluation.h"

#include <gtest/gtest.h>

namespace asparagus::camera {
namespace {

TEST(Separation, AucAndIouOfKnownHistograms) {
  Separation s;
  s.spear[200] = 3;  // three spear pixels at 200, one at 50
  s.spear[50] = 1;
  s.background[50] = 2;  // background: two at 50 (a tie with one spear pixel), six at 10
  s.background[10] = 6;
  // Pairs won: 3 spear x 8 background + 1 spear x (6 + 0.5 * 2) = 31 of 32.
  EXPECT_DOUBLE_EQ(s.RocAuc(), 31.0 / 32.0);
  EXPECT_DOUBLE_EQ(s.IoU(128), 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(s.IoU(50), 4.0 / 6.0);
  EXPECT_EQ(s.BestThreshold(), 51);
}

TEST(Separation, LabelsAtMapBinningIgnoreMixedCells) {
  cv::Mat ids(2, 6, CV_16UC1, cv::Scalar(0));
  ids(cv::Rect(0, 0, 2, 2)).setTo(7);
  ids.at<uint16_t>(1, 3) = 9;
  const cv::Mat l = LabelsForMap(ids);
  EXPECT_EQ(l.at<uint8_t>(0, 0), 1);
  EXPECT_EQ(l.at<uint8_t>(0, 1), 255);
  EXPECT_EQ(l.at<uint8_t>(0, 2), 0);
}

}  // namespace
}  // namespace asparagus::camera

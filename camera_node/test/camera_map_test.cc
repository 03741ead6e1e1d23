// camera_map on bad and unusual input (issue 32, item 6), run as a user runs it: the command
// with files in a temporary folder; exit code, stderr and the written map are checked.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "camera_node/learned_model.pb.h"
#include "common/config.h"

namespace asparagus::camera {
namespace {

struct Result {
  int exit_code;
  std::string out, err;
};

class CameraMap : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("camera_map_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  static std::string Slurp(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  Result Run(const std::string& args) const {
    const std::string command =
        std::string(CAMERA_MAP) + " " + args + " > " + Path("out.txt") + " 2> " + Path("err.txt");
    const int status = std::system(command.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(Path("out.txt")), Slurp(Path("err.txt"))};
  }
  // Soil with a few green stripes, 8-bit BGR (as cv::imwrite takes it).
  static cv::Mat Photo() {
    cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(67, 76, 94));
    for (int x = 6; x < 64; x += 16) bgr(cv::Rect(x, 8, 4, 36)).setTo(cv::Scalar(52, 110, 77));
    cv::Mat noise(bgr.size(), CV_8UC3);
    cv::randu(noise, 0, 6);
    return bgr + noise;
  }
  std::filesystem::path dir_;
};

TEST_F(CameraMap, HelpAndBadOptions) {
  const Result help = Run("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--encoding"), std::string::npos);
  EXPECT_EQ(Run("photo.png --bogus -o m.png").exit_code, 2);
  EXPECT_EQ(Run("photo.png -o m.png --encoding gamma").exit_code, 2);
}

// Without --method, the shipped field config's method and model (deploy/config/camera_node.pbtxt).
TEST_F(CameraMap, DefaultIsTheShippedFieldConfig) {
  cv::imwrite(Path("photo.png"), Photo());
  const Result r = Run(Path("photo.png") + " -o " + Path("map.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto model = LoadConfig<config::LearnedModel>(MODEL_DIR "/learned_field.pbtxt");
  EXPECT_NE(r.out.find("method LEARNED, working threshold " + std::to_string(model.working_threshold())),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.err.find("encoding srgb (a photo"), std::string::npos) << r.err;
  const cv::Mat map = cv::imread(Path("map.png"), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(map.size(), cv::Size(32, 24));
}

TEST_F(CameraMap, GrayscaleIsRefusedNamingTheImage) {
  cv::Mat grey;
  cv::cvtColor(Photo(), grey, cv::COLOR_BGR2GRAY);
  cv::imwrite(Path("grey.png"), grey);
  const Result r = Run(Path("grey.png") + " -o " + Path("map.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(Path("grey.png") + ": grayscale image"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(Path("map.png")));
}

// 12-bit data in a 16-bit PNG (values 0..4095) maps as the same picture in 8 bits, not as a
// nearly black one (0..15 after a plain 16-to-8-bit conversion).
TEST_F(CameraMap, TwelveBitDataInSixteenBitsIsScaled) {
  const cv::Mat photo = Photo();
  cv::Mat twelve;
  photo.convertTo(twelve, CV_16U, 4095.0 / 255);
  cv::imwrite(Path("eight.png"), photo);
  cv::imwrite(Path("twelve.png"), twelve);
  ASSERT_EQ(Run(Path("eight.png") + " -o " + Path("a.png")).exit_code, 0);
  const Result r = Run(Path("twelve.png") + " -o " + Path("b.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("read as 12-bit data, scaled to 8 bits (x 255/4095)"), std::string::npos) << r.err;
  const cv::Mat a = cv::imread(Path("a.png"), cv::IMREAD_UNCHANGED), b = cv::imread(Path("b.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(a.size(), b.size());
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_LE(cv::countNonZero(diff > 2), static_cast<int>(a.total() / 50));  // rounding of 12 to 8 bits
}

TEST_F(CameraMap, TruncatedJpegIsAnError) {
  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", Photo(), jpeg);
  std::ofstream(Path("cut.jpg"), std::ios::binary).write(reinterpret_cast<const char*>(jpeg.data()),
                                                        static_cast<std::streamsize>(jpeg.size() / 2));
  const Result r = Run(Path("cut.jpg") + " -o " + Path("map.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(Path("cut.jpg") + ": truncated JPEG"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(Path("map.png")));
  std::ofstream(Path("whole.jpg"), std::ios::binary).write(reinterpret_cast<const char*>(jpeg.data()),
                                                          static_cast<std::streamsize>(jpeg.size()));
  EXPECT_EQ(Run(Path("whole.jpg") + " -o " + Path("map.png")).exit_code, 0);
}

TEST_F(CameraMap, TooSmallImageIsNamed) {
  cv::imwrite(Path("dot.png"), cv::Mat(1, 1, CV_8UC3, cv::Scalar(60, 120, 80)));
  const Result r = Run(Path("dot.png") + " -o " + Path("map.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(Path("dot.png") + ": 1x1 pixels"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("camera '"), std::string::npos) << r.err;
}

TEST_F(CameraMap, UnknownOutputExtensionIsOneClearLine) {
  cv::imwrite(Path("photo.png"), Photo());
  const Result r = Run(Path("photo.png") + " -o " + Path("map.xyz"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("cannot write '" + Path("map.xyz") + "': OpenCV has no writer for the extension '.xyz'"),
            std::string::npos)
      << r.err;
}

// A grower's folder: photos (JPEG, sRGB) and PNG masks (255 spear, 0 background, 128 ignore);
// camera_train fits a model to them, camera_separation scores it on another folder.
TEST_F(CameraMap, TrainAndScoreOnFoldersOfPhotos) {
  auto folder = [&](const std::string& name, int seed) {
    std::filesystem::create_directories(Path(name + "/images"));
    std::filesystem::create_directories(Path(name + "/masks"));
    cv::RNG rng(seed);
    for (int i = 0; i < 3; ++i) {
      cv::Mat bgr(96, 128, CV_8UC3, cv::Scalar(67, 76, 94)), mask(96, 128, CV_8UC1, cv::Scalar(0));
      for (int k = 0; k < 4; ++k) {
        const int x = rng.uniform(4, 116);
        bgr(cv::Rect(x, 10, 6, 80)).setTo(cv::Scalar(52, 71 + rng.uniform(0, 20), 77));
        mask(cv::Rect(x, 10, 6, 80)).setTo(255);
        mask(cv::Rect(x - 1, 10, 1, 80)).setTo(128);  // the edge: ignored
      }
      cv::Mat noise(bgr.size(), CV_8UC3);
      rng.fill(noise, cv::RNG::UNIFORM, 0, 8);
      cv::imwrite(Path(name + "/images/" + std::to_string(i) + ".jpg"), bgr + noise);
      cv::imwrite(Path(name + "/masks/" + std::to_string(i) + ".png"), mask);
    }
  };
  folder("train", 1);
  folder("test", 2);
  const std::string bin = std::filesystem::path(CAMERA_MAP).parent_path().string();
  const std::string train = bin + "/camera_train --images " + Path("train/images") + " --masks " +
                            Path("train/masks") + " -o " + Path("model.pbtxt") + " > " + Path("log.txt");
  ASSERT_EQ(std::system(train.c_str()), 0) << Slurp(Path("log.txt"));
  const std::string score = bin + "/camera_separation --images grower=" + Path("test/images") + ":" +
                            Path("test/masks") + " --model " + Path("model.pbtxt") + " > " + Path("table.txt");
  ASSERT_EQ(std::system(score.c_str()), 0);
  const std::string table = Slurp(Path("table.txt"));
  const size_t row = table.find("| grower | LEARNED model |");
  ASSERT_NE(row, std::string::npos) << table;
  EXPECT_GT(std::stod(table.substr(row + 26, 6)), 0.99) << table;
  // A mask value other than 0, 128 and 255 is named.
  cv::imwrite(Path("train/masks/0.png"), cv::Mat(96, 128, CV_8UC1, cv::Scalar(7)));
  const std::string bad = bin + "/camera_train --images " + Path("train/images") + " --masks " + Path("train/masks") +
                          " -o " + Path("model2.pbtxt") + " > /dev/null 2> " + Path("err.txt");
  EXPECT_NE(std::system(bad.c_str()), 0);
  EXPECT_NE(Slurp(Path("err.txt")).find(Path("train/masks/0.png") + ": value 7 at (0, 0)"), std::string::npos)
      << Slurp(Path("err.txt"));
}

}  // namespace
}  // namespace asparagus::camera

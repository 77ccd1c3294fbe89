#include "common/json_io.h"

#include <filesystem>
#include <functional>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/file_io.h"
#include "common/json_reader.h"

namespace smnet {
namespace {

using ::testing::HasSubstr;

ObjectMap ExampleMap(int dim, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  ObjectMap map;
  map.env = EnvId("lab");
  map.tour = TourId("t1");
  map.descriptor_dim = dim;
  for (int i = 0; i < 5; ++i) {
    MapObject o;
    o.uid = ObjectUid(100 + i);
    o.label = i % 2 ? "chair" : "shoe";
    o.score = 0.5 + 0.1 * i;
    o.box.center = Eigen::Vector3d(n(rng), n(rng), n(rng));
    o.box.size = Eigen::Vector3d(0.5 + i, 0.25, 1.0 / 3.0);
    o.box.yaw = 0.1 * i - 0.2;
    for (int k = 0; k < dim; ++k) o.descriptor.push_back(n(rng));
    if (i != 2) o.class_probabilities = {0.125f * static_cast<float>(i), 1.0f - 0.125f * static_cast<float>(i), 1.0f / 3.0f};
    map.objects.push_back(o);
  }
  // The last object again as a weaker detection, a candidate (uid 0).
  map.candidates.push_back(map.objects.back());
  map.candidates.back().uid = ObjectUid();
  map.candidates.back().score = 0.25;
  return map;
}

std::string ErrorOf(const std::string& json) {
  try {
    ObjectMapFromJson(json, "map.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonIo, ObjectMapRoundTripsExactly) {
  const ObjectMap map = ExampleMap(256, 1);
  const ObjectMap back = ObjectMapFromJson(ObjectMapToJson(map), "map.json");
  EXPECT_EQ(back.env, map.env);
  EXPECT_EQ(back.tour, map.tour);
  ASSERT_EQ(back.objects.size(), map.objects.size());
  for (size_t i = 0; i < map.objects.size(); ++i) {
    const MapObject& a = map.objects[i];
    const MapObject& b = back.objects[i];
    EXPECT_EQ(a.uid, b.uid);
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.score, b.score);
    EXPECT_EQ(a.box.center, b.box.center);
    EXPECT_EQ(a.box.size, b.box.size);
    EXPECT_EQ(a.box.yaw, b.box.yaw);
    EXPECT_EQ(a.descriptor, b.descriptor);
    EXPECT_EQ(a.class_probabilities, b.class_probabilities);  // object 2 has none, and none is written
  }
  ASSERT_EQ(back.candidates.size(), 1u);
  EXPECT_EQ(back.candidates[0].score, 0.25);
  EXPECT_EQ(back.candidates[0].descriptor, map.candidates[0].descriptor);
  // A map without candidates writes none and reads none back.
  ObjectMap plain = map;
  plain.candidates.clear();
  const std::string text = ObjectMapToJson(plain, -1);
  EXPECT_EQ(text.find("candidates"), std::string::npos);
  EXPECT_TRUE(ObjectMapFromJson(text, "map.json").candidates.empty());
}

TEST(JsonIo, BoxRoundTripsAndRejectsBadSizes) {
  Box3 box;
  box.center = Eigen::Vector3d(1.0 / 3.0, -2.0, 0.7);
  box.size = Eigen::Vector3d(0.1, 0.2, 0.3);
  box.yaw = -3.0;
  const Box3 back = BoxFromJson(BoxToJson(box));
  EXPECT_EQ(back.center, box.center);
  EXPECT_EQ(back.size, box.size);
  EXPECT_EQ(back.yaw, box.yaw);
  EXPECT_THROW(BoxFromJson(R"({"center":[0,0,0],"size":[1,0,1],"yaw":0})"), InputError);
  EXPECT_THROW(BoxFromJson(R"({"center":[0,0],"size":[1,1,1],"yaw":0})"), InputError);
}

TEST(JsonIo, PosesAndCamerasRoundTripAndBadOnesNameTheirPath) {
  const JsonReader reader("views.json");
  const Rigid3d pose(Eigen::Quaterniond(0.6, 0.0, 0.0, 0.8), Eigen::Vector3d(1.0 / 3.0, -2.0, 1.5));
  const Rigid3d back = reader.Pose(PoseToJsonValue(pose), "$.pose");
  EXPECT_EQ(back.translation, pose.translation);
  EXPECT_EQ(back.rotation.coeffs(), pose.rotation.coeffs());
  const PinholeCamera camera{320, 240, 160.0, 161.0, 159.5, 119.5};
  const PinholeCamera camera_back = reader.Camera(CameraToJsonValue(camera), "$.camera");
  EXPECT_EQ(camera_back.width, 320);
  EXPECT_EQ(camera_back.height, 240);
  EXPECT_EQ(camera_back.fy, 161.0);
  EXPECT_EQ(camera_back.cy, 119.5);

  const auto error = [&](const std::function<void()>& read) {
    try {
      read();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error([&] { reader.Pose(nlohmann::json::array({0, 0, 0, 0, 0, 0, 0}), "$.p"); }),
            "views.json: $.p: the rotation quaternion is zero");
  EXPECT_EQ(error([&] { reader.Pose(nlohmann::json::array({0, 0, 0, 1, 0, 0}), "$.p"); }),
            "views.json: $.p: expected an array of 7 items");
  EXPECT_EQ(error([&] { reader.Pose(nlohmann::json::array({0, "x", 0, 1, 0, 0, 0}), "$.p"); }),
            "views.json: $.p[1]: expected a number");
  nlohmann::json bad = CameraToJsonValue(camera);
  bad["width"] = 0;
  EXPECT_EQ(error([&] { reader.Camera(bad, "$.camera"); }), "views.json: $.camera.width: must be in [1, 16384]");
  bad = CameraToJsonValue(camera);
  bad["fx"] = -1.0;
  EXPECT_EQ(error([&] { reader.Camera(bad, "$.camera"); }), "views.json: $.camera.fx: must be > 0");
  bad = CameraToJsonValue(camera);
  bad["cx"] = 1e7;
  EXPECT_THAT(error([&] { reader.Camera(bad, "$.camera"); }), HasSubstr("views.json: $.camera: "));
  bad.erase("cx");
  EXPECT_EQ(error([&] { reader.Camera(bad, "$.camera"); }), "views.json: $.camera: missing field 'cx'");
}

TEST(JsonIo, ErrorsNameTheSourceAndThePath) {
  EXPECT_THAT(ErrorOf("{"), HasSubstr("map.json: not valid JSON"));
  EXPECT_THAT(ErrorOf(R"({"schema":"other"})"), HasSubstr("$.schema"));
  ObjectMap without_candidates = ExampleMap(4, 2);
  without_candidates.candidates.clear();
  std::string text = ObjectMapToJson(without_candidates, -1);
  const std::string with_candidates = ObjectMapToJson(ExampleMap(4, 2), -1);
  std::string bad = text;
  bad.replace(bad.find("\"score\":"), 8, "\"score\":7,\"x\":");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.objects[0].score: must be in [0, 1]"));
  bad = text;
  bad.replace(bad.find("\"descriptor_dim\":4"), 18, "\"descriptor_dim\":5");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.objects[0].descriptor: has 4 values, descriptor_dim is 5"));
  bad = text;
  bad.replace(bad.find("\"env\":\"lab\""), 11, "\"env\":\"../x\"");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("invalid environment id"));
  bad = text;
  bad.replace(bad.find("\"label\":\"shoe\""), 14, "\"label\":3");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.objects[0].label: expected a string"));
  bad = with_candidates;
  bad.replace(bad.find("\"score\":0.25"), 12, "\"score\":-1");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.candidates[0].score: must be in [0, 1]"));
  bad = with_candidates;
  bad.replace(bad.find("\"candidates\":["), 14, "\"candidates\":7,\"x\":[");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.candidates: expected an array"));
  bad = text;
  bad.replace(bad.find("\"class_probabilities\":[0.0"), 26, "\"class_probabilities\":[1.5");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.objects[0].class_probabilities[0]: must be in [0, 1]"));
  bad = text;
  bad.replace(bad.find("\"class_probabilities\":[0.0"), 26, "\"class_probabilities\":7,\"y\":[0.0");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("$.objects[0].class_probabilities: expected an array of numbers"));
  bad = text;
  bad.replace(bad.find("\"version\":1"), 11, "\"version\":2");
  EXPECT_THAT(ErrorOf(bad), HasSubstr("unsupported version"));
}

TEST(JsonIo, FilesAreWrittenAtomicallyAndReadBack) {
  const std::string dir = ::testing::TempDir() + "/smnet_json_io_test";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/map.json";
  WriteObjectMap(path, ExampleMap(8, 3));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_EQ(ReadObjectMap(path).objects.size(), 5u);
  WriteFileAtomically(path, std::string("replaced"));
  EXPECT_EQ(ReadFileToString(path), "replaced");
  EXPECT_THAT([&] { ReadObjectMap(dir + "/missing.json"); }, ::testing::ThrowsMessage<InputError>(HasSubstr("missing.json")));
  EXPECT_THROW(WriteFileAtomically(dir + "/no/such/dir/f", std::string("x")), InputError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace smnet

#include "common/options.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/draco_codec.h"
#include "common/point_cloud_ops.h"

namespace smnet {
namespace {

using ::testing::HasSubstr;

struct ExampleOptions {
  int count = 3;
  double rate = 0.5;
  bool enabled = false;
  std::string mode = "fast";
  std::vector<std::string> names;
  void Check() const {
    CheckOptionRange("ExampleOptions", "count", count, 1, 10);
    CheckOptionPositive("ExampleOptions", "rate", rate);
    if (mode != "fast" && mode != "exact") throw OptionsError("ExampleOptions.mode = " + mode + ": must be fast or exact");
  }
};

void ReadOptions(const OptionsNode& node, ExampleOptions* options) {
  node.Get("count", &options->count);
  node.Get("rate", &options->rate);
  node.Get("enabled", &options->enabled);
  node.Get("mode", &options->mode);
  node.Get("names", &options->names);
}

std::string ErrorOf(const std::string& yaml) {
  try {
    ExampleOptions options;
    LoadOptions(OptionsNode::Parse(yaml, "example.yaml").Child("example"), &options);
  } catch (const OptionsError& e) {
    return e.what();
  }
  return "";
}

TEST(Options, ReadsValuesAndKeepsDefaultsForAbsentKeys) {
  ExampleOptions options;
  LoadOptions(OptionsNode::Parse("example: {count: 7, enabled: true, names: [a, b]}", "x.yaml").Child("example"),
              &options);
  EXPECT_EQ(options.count, 7);
  EXPECT_TRUE(options.enabled);
  EXPECT_DOUBLE_EQ(options.rate, 0.5);
  EXPECT_EQ(options.names, (std::vector<std::string>{"a", "b"}));
}

TEST(Options, UnknownKeyNamesFileKeyAndKnownKeys) {
  const std::string error = ErrorOf("example: {cuont: 2}");
  EXPECT_THAT(error, HasSubstr("example.yaml"));
  EXPECT_THAT(error, HasSubstr("example.cuont"));
  EXPECT_THAT(error, HasSubstr("unknown key"));
  EXPECT_THAT(error, HasSubstr("count"));
}

TEST(Options, OutOfRangeValueNamesFileFieldAndRange) {
  const std::string error = ErrorOf("example: {count: 11}");
  EXPECT_THAT(error, HasSubstr("example.yaml"));
  EXPECT_THAT(error, HasSubstr("count = 11"));
  EXPECT_THAT(error, HasSubstr("[1, 10]"));
  EXPECT_THAT(ErrorOf("example: {rate: -1}"), HasSubstr("rate = -1: must be > 0"));
  EXPECT_THAT(ErrorOf("example: {rate: .nan}"), HasSubstr("must be > 0"));
  EXPECT_THAT(ErrorOf("example: {rate: .inf}"), HasSubstr("must be > 0"));
}

TEST(Options, WrongTypesAreNamed) {
  EXPECT_THAT(ErrorOf("example: {count: 2.5}"), HasSubstr("'2.5' is not an integer"));
  EXPECT_THAT(ErrorOf("example: {enabled: maybe}"), HasSubstr("is not a boolean"));
  EXPECT_THAT(ErrorOf("example: {count: [1]}"), HasSubstr("expected an integer"));
  EXPECT_THAT(ErrorOf("example: {names: abc}"), HasSubstr("expected a list of strings"));
  EXPECT_THAT(ErrorOf("example: 3"), HasSubstr("must be a mapping"));
  EXPECT_THAT(ErrorOf("other: {}"), HasSubstr("missing section"));
  EXPECT_THAT(ErrorOf("example: {count: 1"), HasSubstr("not valid YAML"));
}

// YAML itself would read the first of two equal keys and ignore the second.
TEST(Options, KeyGivenTwiceIsNamed) {
  EXPECT_THAT(ErrorOf("example:\n  count: 2\n  count: 3\n"), HasSubstr("key 'example.count' appears twice"));
  EXPECT_THAT(ErrorOf("example: {count: 2}\nexample: {count: 3}\n"), HasSubstr("key 'example' appears twice"));
  EXPECT_THAT(ErrorOf("example: {list: [{a: 1, a: 2}]}"), HasSubstr("key 'example.list.a' appears twice"));
}

TEST(Options, MissingFileIsNamed) {
  try {
    OptionsNode::LoadFile("/nonexistent/smnet.yaml");
    FAIL();
  } catch (const OptionsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/smnet.yaml"));
  }
}

TEST(Options, ShippedCommonConfigLoads) {
  const auto voxel = LoadOptionsFile<VoxelGridOptions>("configs/common.yaml", "voxel_grid");
  EXPECT_DOUBLE_EQ(voxel.voxel_size, 0.03);
  EXPECT_EQ(LoadOptionsFile<DracoEncodeOptions>("configs/common.yaml", "draco_encode").position_bits, 11);
  EXPECT_EQ(LoadOptionsFile<DecodeLimits>("configs/common.yaml", "decode_limits").max_points, 20000000);
}

}  // namespace
}  // namespace smnet

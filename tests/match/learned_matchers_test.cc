// The learned matchers end to end on seeded toy episodes: each kind trains, is saved, loads back and
// re-identifies held-out objects; the dustbin kinds leave added objects unmatched; bad files are errors.
#include <filesystem>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/file_io.h"
#include "server/match/hungarian_matchers.h"
#include "server/match/learned_matchers.h"

namespace smnet::match {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
constexpr int kDim = 16;

// A's objects have random descriptors whose first half is the object's identity and whose second half is
// loud nuisance (redrawn in each tour); B holds noisy, shuffled copies of the first `kept` of A's objects and
// `added` new ones. Raw L2 is dominated by the nuisance, so matching well needs learning.
MatchEpisode ToyEpisode(uint32_t seed, int num_a = 6, int kept = 4, int added = 2) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  MatchEpisode e;
  e.id = "toy-" + std::to_string(seed);
  for (int i = 0; i < num_a; ++i) {
    Detection d;
    for (int k = 0; k < kDim; ++k) d.descriptor.push_back(normal(rng) * (k < kDim / 2 ? 1.0f : 2.0f));
    e.a.push_back(d);
  }
  std::vector<int> order(static_cast<size_t>(kept + added));
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  e.b.resize(order.size());
  for (size_t slot = 0; slot < order.size(); ++slot) {
    const int source = order[slot];
    Detection d;
    for (int k = 0; k < kDim; ++k) {
      const bool identity = k < kDim / 2 && source < kept;
      d.descriptor.push_back(identity ? e.a[static_cast<size_t>(source)].descriptor[static_cast<size_t>(k)] + 0.15f * normal(rng)
                                      : normal(rng) * (k < kDim / 2 ? 1.0f : 2.0f));
    }
    e.b[slot] = d;
    if (source < kept) {
      e.pairs.emplace_back(source, static_cast<int>(slot));
    } else {
      e.unmatched_b.push_back(static_cast<int>(slot));
    }
  }
  std::sort(e.pairs.begin(), e.pairs.end());
  for (int i = kept; i < num_a; ++i) e.unmatched_a.push_back(i);
  std::sort(e.unmatched_b.begin(), e.unmatched_b.end());
  return e;
}

MatcherTrainerOptions SmallOptions(const std::string& kind) {
  MatcherTrainerOptions options = MatcherTrainerOptions::ForKind(kind);
  options.matcher.descriptor_dim = kDim;
  options.matcher.net.descriptor_dim = kDim;
  options.matcher.net.projection_dim = kDim;
  options.matcher.net.attention_mlp = {16, 8, 1};
  options.matcher.net.dustbin_mlp = {16, 8, 1};
  options.matcher.net.sinkhorn_iterations = 30;
  options.matcher.projection = std::vector<int>(static_cast<size_t>(kind[0] == 'h' ? kind[1] - '0' : 1), kDim);
  options.epochs = kind[0] == 'h' ? 15 : 40;
  options.threads = 1;
  return options;
}

fs::path TempFile(const std::string& name) {
  return fs::temp_directory_path() / ("smnet_learned_matchers_" + name + "_" + std::to_string(::getpid()) + ".pt");
}

TEST(LearnedMatchers, EachKindTrainsAndReidentifiesHeldOutObjects) {
  std::vector<MatchEpisode> train;
  for (uint32_t s = 0; s < 48; ++s) train.push_back(ToyEpisode(100 + s));
  // How many true pairs a matcher gets right over 10 held-out episodes, and how many B objects without a
  // counterpart it leaves unmatched.
  auto score = [](const Matcher& matcher, int* correct, int* total, int* added_unmatched, int* added) {
    *correct = *total = *added_unmatched = *added = 0;
    for (uint32_t s = 0; s < 10; ++s) {
      const MatchEpisode e = ToyEpisode(900 + s);
      const MatchResult result = matcher.Match(e.a, e.b);
      result.Check(static_cast<int>(e.a.size()), static_cast<int>(e.b.size()));
      for (const auto& pair : e.pairs) {
        ++*total;
        *correct += std::find(result.pairs.begin(), result.pairs.end(), pair) != result.pairs.end();
      }
      for (int j : e.unmatched_b) {
        ++*added;
        *added_unmatched += std::find(result.unmatched_b.begin(), result.unmatched_b.end(), j) != result.unmatched_b.end();
      }
    }
  };
  int raw_correct = 0, total = 0, added_unmatched = 0, added = 0;
  score(HungarianL2Matcher(), &raw_correct, &total, &added_unmatched, &added);
  for (const std::string kind : {"h1l", "h2l", "h3l", "sinkhorn", "smnet"}) {
    const fs::path path = TempFile(kind);
    const MatcherTrainingSummary summary = TrainMatcher(train, SmallOptions(kind), path.string());
    EXPECT_LT(summary.epoch_loss.back(), summary.epoch_loss.front()) << kind;
    const LearnedMatcher matcher(path.string());
    EXPECT_EQ(matcher.name(), LearnedMatcherName(kind));
    int correct = 0;
    score(matcher, &correct, &total, &added_unmatched, &added);
    // The nuisance half misleads raw L2; every learned kind must see past it.
    EXPECT_GE(correct, total * 7 / 10) << kind;
    EXPECT_GT(correct, raw_correct + total / 10) << kind << " against H-L2 " << raw_correct << " of " << total;
    // The Hungarian kinds always pair min(nA, nB) objects; the dustbins leave most added ones alone.
    if (kind == "sinkhorn" || kind == "smnet") {
      EXPECT_GE(added_unmatched, added * 7 / 10) << kind;
    }
    fs::remove(path);
  }
}

TEST(LearnedMatchers, EmptyMapsAndWrongDescriptorLengths) {
  std::vector<MatchEpisode> train = {ToyEpisode(1), ToyEpisode(2)};
  const fs::path path = TempFile("empty");
  MatcherTrainerOptions options = SmallOptions("smnet");
  options.epochs = 1;
  TrainMatcher(train, options, path.string());
  const LearnedMatcher matcher(path.string());
  const MatchEpisode e = ToyEpisode(3);
  const MatchResult none = matcher.Match({}, e.b);
  EXPECT_TRUE(none.pairs.empty());
  EXPECT_EQ(none.unmatched_b.size(), e.b.size());
  std::vector<Detection> short_descriptor = e.a;
  short_descriptor[2].descriptor.pop_back();
  try {
    matcher.Match(short_descriptor, e.b);
    FAIL() << "a short descriptor was accepted";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("object 2 of map A"));
  }
  train[0].pairs.emplace_back(0, 99);
  EXPECT_THROW(TrainMatcher(train, options, path.string()), InputError);
  fs::remove(path);
}

TEST(LearnedMatchers, BadFilesAndOptionsAreNamed) {
  const fs::path garbage = TempFile("garbage");
  WriteFileAtomically(garbage.string(), std::string("not a model"));
  try {
    LearnedMatcher bad(garbage.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(garbage.filename().string()));
  }
  fs::remove(garbage);
  EXPECT_THROW(LearnedMatcher((fs::temp_directory_path() / "no-such-matcher.pt").string()), InputError);
  MatcherTrainerOptions options = MatcherTrainerOptions::ForKind("h2l");
  options.matcher.projection = {256};
  EXPECT_THROW(options.Check(), OptionsError);
  EXPECT_THROW(LearnedMatcherName("h4l"), OptionsError);
}

}  // namespace
}  // namespace smnet::match

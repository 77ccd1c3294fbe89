#include "common/ids.h"

#include <type_traits>
#include <vector>
#include <unordered_set>

#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet {
namespace {

TEST(Ids, NamesThatAreSafeFileNamesAreAccepted) {
  EXPECT_EQ(EnvId("lab-3").str(), "lab-3");
  EXPECT_EQ(TourId("2026.12.13_a").str(), "2026.12.13_a");
  EXPECT_NO_THROW(EnvId(std::string(64, 'a')));
}

TEST(Ids, UnsafeNamesAreRejectedWithTheKindOfId) {
  for (const std::string& bad : std::vector<std::string>{"", "..", ".hidden", "a/b", "a b", "ä", std::string(65, 'a')}) {
    try {
      EnvId id(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("environment id"), std::string::npos);
    }
  }
  EXPECT_THROW(TourId("../etc"), InputError);
}

TEST(Ids, TypesDoNotMixAndHash) {
  static_assert(!std::is_convertible_v<EnvId, TourId>);
  static_assert(!std::is_convertible_v<uint64_t, ObjectUid>);
  EXPECT_FALSE(ObjectUid().valid());
  EXPECT_TRUE(ObjectUid(5).valid());
  std::unordered_set<ObjectUid> uids = {ObjectUid(1), ObjectUid(2), ObjectUid(1)};
  EXPECT_EQ(uids.size(), 2u);
  std::unordered_set<EnvId> envs = {EnvId("a"), EnvId("b"), EnvId("a")};
  EXPECT_EQ(envs.size(), 2u);
  EXPECT_LT(TourId("a"), TourId("b"));
}

}  // namespace
}  // namespace smnet

#include "common/object_state.h"

#include <set>
#include <string>

#include <gtest/gtest.h>

#include "common/error.h"

namespace smnet {
namespace {

TEST(ObjectStateTest, NamesRoundTripForEveryState) {
  const char* const expected[kNumObjectStates] = {"unchanged", "moved", "added", "removed", "unobserved"};
  std::set<std::string> names;
  for (int s = 0; s < kNumObjectStates; ++s) {
    const ObjectState state = static_cast<ObjectState>(s);
    EXPECT_STREQ(ObjectStateName(state), expected[s]);
    EXPECT_EQ(ObjectStateFromName(ObjectStateName(state)), state);
    names.insert(ObjectStateName(state));
  }
  EXPECT_EQ(names.size(), static_cast<size_t>(kNumObjectStates));
  EXPECT_EQ(static_cast<int>(ObjectState::kUnobserved), kNumObjectStates - 1);
}

TEST(ObjectStateTest, UnknownNameIsAnInputErrorNamingItAndTheValidNames) {
  try {
    ObjectStateFromName("gone");
    FAIL() << "accepted 'gone'";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'gone'"), std::string::npos) << message;
    for (const char* name : {"unchanged", "moved", "added", "removed", "unobserved"}) {
      EXPECT_NE(message.find(name), std::string::npos) << message;
    }
  }
  EXPECT_THROW(ObjectStateFromName(""), InputError);
  EXPECT_THROW(ObjectStateFromName("Moved"), InputError);
}

}  // namespace
}  // namespace smnet

#include "proto/messages.h"

#include <gtest/gtest.h>

namespace smnet::proto {
namespace {

TEST(MessagesTest, StateNames) {
  EXPECT_STREQ(TourStateName(TourState::kReceiving), "receiving");
  EXPECT_STREQ(TourStateName(TourState::kBusy), "busy");
  EXPECT_STREQ(ObjectStateName(ObjectState::kMoved), "moved");
  EXPECT_STREQ(ObjectStateName(ObjectState::kRemoved), "removed");
  EXPECT_STREQ(ObjectStateName(ObjectState::kUnobserved), "unobserved");
}

TEST(MessagesTest, FinalStates) {
  EXPECT_FALSE(IsFinal(TourState::kQueued));
  EXPECT_FALSE(IsFinal(TourState::kMatching));
  EXPECT_TRUE(IsFinal(TourState::kDone));
  EXPECT_TRUE(IsFinal(TourState::kFailed));
  EXPECT_TRUE(IsFinal(TourState::kBusy));
}

TEST(MessagesTest, NowIsNanosecondsSinceTheEpoch) {
  const uint64_t now = NowNs();
  EXPECT_GT(now, uint64_t{1'700'000'000} * 1'000'000'000);  // after November 2023
  EXPECT_GE(NowNs(), now);
}

}  // namespace
}  // namespace smnet::proto

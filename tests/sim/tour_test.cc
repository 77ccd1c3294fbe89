#include "sim/tour.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/box3.h"
#include "common/error.h"
#include "sim/mesh.h"
#include "tests/sim/scene_fixtures.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

using fixtures::AddBoxInstance;

// Two 5 x 5 m rooms side by side over [0, 10] x [0, 5], split by a wall at x = 5 with (or without)
// a 1.1 m doorway at y in [2, 3.1]; the left room has a table.
Environment TwoRooms(bool doorway) {
  Environment environment;
  Scene& scene = environment.scene;
  AddBoxInstance(&scene, {5.0, 2.5, -0.05}, {10.0, 5.0, 0.1});
  AddBoxInstance(&scene, {-0.05, 2.5, 1.25}, {0.1, 5.2, 2.5});
  AddBoxInstance(&scene, {10.05, 2.5, 1.25}, {0.1, 5.2, 2.5});
  AddBoxInstance(&scene, {5.0, -0.05, 1.25}, {10.0, 0.1, 2.5});
  AddBoxInstance(&scene, {5.0, 5.05, 1.25}, {10.0, 0.1, 2.5});
  if (doorway) {
    AddBoxInstance(&scene, {5.0, 1.0, 1.25}, {0.1, 2.0, 2.5});
    AddBoxInstance(&scene, {5.0, 4.05, 1.25}, {0.1, 1.9, 2.5});
  } else {
    AddBoxInstance(&scene, {5.0, 2.5, 1.25}, {0.1, 5.0, 2.5});
  }
  AddBoxInstance(&scene, {2.0, 3.5, 0.375}, {1.2, 0.8, 0.75});
  environment.floor_z = 0.0;
  environment.ceiling_z = 2.5;
  return environment;
}

struct Action {
  bool forward = false;
  double turn = 0.0;
};

// The single action that takes pose `a` to pose `b`, or fails the test when there is none.
Action ActionBetween(const AgentPose& a, const AgentPose& b, const TourOptions& options) {
  Action action;
  const Eigen::Vector2d d = b.xy - a.xy;
  if (d.norm() > 1e-9) {
    action.forward = true;
    EXPECT_NEAR(d.norm(), options.step_forward, 1e-9);
    EXPECT_EQ(a.heading, b.heading);
    EXPECT_NEAR(d.x(), options.step_forward * std::cos(a.heading), 1e-9);
    EXPECT_NEAR(d.y(), options.step_forward * std::sin(a.heading), 1e-9);
  } else {
    action.turn = WrapAngle(b.heading - a.heading);
    EXPECT_GT(std::abs(action.turn), 0.0);
    EXPECT_LE(std::abs(action.turn), options.turn_max_degrees * kPi / 180.0 + 1e-9);
  }
  return action;
}

double GridPathLength(const std::vector<Eigen::Vector2d>& path) {
  double length = 0.0;
  for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

// Checks the properties every tour must have on `nav`.
void ExpectValidTour(const NavigationMap& nav, const Tour& tour, const TourOptions& options) {
  ASSERT_FALSE(tour.poses.empty());
  ASSERT_LE(tour.poses.size(), static_cast<size_t>(options.max_steps));
  for (size_t i = 0; i < tour.poses.size(); ++i) {
    int ix = 0, iy = 0;
    ASSERT_TRUE(nav.CellOf(tour.poses[i].xy, &ix, &iy));
    ASSERT_TRUE(nav.IsFloor(ix, iy)) << i;
    ASSERT_GE(nav.Clearance(ix, iy), options.path_clearance - nav.cell_size()) << i;
    ASSERT_GE(tour.poses[i].heading, -kPi);
    ASSERT_LT(tour.poses[i].heading, kPi);
    if (i > 0) ActionBetween(tour.poses[i - 1], tour.poses[i], options);
  }

  ASSERT_FALSE(tour.stops.empty());
  EXPECT_EQ(tour.stops.front(), 0u);
  for (size_t s = 0; s < tour.stops.size(); ++s) {
    ASSERT_LT(tour.stops[s], tour.poses.size());
    if (s > 0) {
      ASSERT_GT(tour.stops[s], tour.stops[s - 1]);
    }
    const Eigen::Vector2d& xy = tour.poses[tour.stops[s]].xy;
    int ix = 0, iy = 0;
    ASSERT_TRUE(nav.CellOf(xy, &ix, &iy));
    // Stops are candidate cell centres at least min_clearance from obstacles, min_hop from each other.
    EXPECT_EQ(xy, nav.CellCenter(ix, iy));
    EXPECT_GE(nav.Clearance(ix, iy), options.min_clearance);
    for (size_t r = 0; r < s; ++r) {
      EXPECT_GE((xy - tour.poses[tour.stops[r]].xy).norm(), options.min_hop) << r << " " << s;
    }
  }

  // The look-around before the first step faces every direction within one turn increment.
  std::vector<double> headings;
  for (size_t i = 0; i < tour.poses.size() && tour.poses[i].xy == tour.poses[0].xy; ++i) {
    headings.push_back(tour.poses[i].heading);
  }
  std::sort(headings.begin(), headings.end());
  double largest_gap = headings.front() + 2.0 * kPi - headings.back();
  for (size_t i = 1; i < headings.size(); ++i) largest_gap = std::max(largest_gap, headings[i] - headings[i - 1]);
  EXPECT_LE(largest_gap, options.turn_max_degrees * kPi / 180.0 + 1e-9);

  // Smoothed legs are no longer than the grid's shortest paths, plus the two steps onto each stop.
  for (size_t s = 1; s < tour.stops.size(); ++s) {
    size_t forward = 0;
    for (size_t i = tour.stops[s - 1] + 1; i <= tour.stops[s]; ++i) {
      forward += tour.poses[i].xy != tour.poses[i - 1].xy;
    }
    const double walked = forward * options.step_forward;
    const std::vector<Eigen::Vector2d> path = nav.ShortestPath(tour.poses[tour.stops[s - 1]].xy,
                                                               tour.poses[tour.stops[s]].xy, options.path_clearance);
    ASSERT_FALSE(path.empty());
    EXPECT_LE(walked, GridPathLength(path) + 2.0 * options.step_forward) << s;
    EXPECT_GE(walked, (tour.poses[tour.stops[s]].xy - tour.poses[tour.stops[s - 1]].xy).norm() - 1e-9) << s;
  }
}

TEST(PlanTour, VisitsBothRoomsWithSingleActionSteps) {
  const Environment environment = TwoRooms(/*doorway=*/true);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const TourOptions options;
  for (uint64_t seed : {1, 2, 3}) {
    std::mt19937_64 rng(seed);
    const Tour tour = PlanTour(nav, options, &rng);
    SCOPED_TRACE(seed);
    ExpectValidTour(nav, tour, options);
    int left = 0, right = 0;
    for (size_t stop : tour.stops) (tour.poses[stop].xy.x() < 5.0 ? left : right)++;
    EXPECT_GE(left, 2);
    EXPECT_GE(right, 2);
    // Candidates cover [1, 4] x [1, 4] in each room; hops of at least 2 m leave a handful per room.
    EXPECT_LE(tour.stops.size(), 16u);
    EXPECT_LT(tour.poses.size(), static_cast<size_t>(options.max_steps));
  }
}

TEST(PlanTour, IsDeterministicInTheSeed) {
  const Environment environment = TwoRooms(/*doorway=*/true);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const TourOptions options;
  std::mt19937_64 rng_a(42), rng_b(42), rng_c(43);
  const Tour a = PlanTour(nav, options, &rng_a);
  const Tour b = PlanTour(nav, options, &rng_b);
  const Tour c = PlanTour(nav, options, &rng_c);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    ASSERT_EQ(a.poses[i].xy, b.poses[i].xy);
    ASSERT_EQ(a.poses[i].heading, b.poses[i].heading);
  }
  EXPECT_EQ(a.stops, b.stops);
  EXPECT_FALSE(a.poses.size() == c.poses.size() && a.poses.front().xy == c.poses.front().xy &&
               a.poses.back().xy == c.poses.back().xy);
}

TEST(PlanTour, RunsInTheConnectedPartWithTheMostCandidates) {
  // Without the doorway the rooms are apart, and the table leaves the left one fewer candidates.
  const Environment environment = TwoRooms(/*doorway=*/false);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  const TourOptions options;
  for (uint64_t seed : {4, 5, 6, 7}) {
    std::mt19937_64 rng(seed);
    const Tour tour = PlanTour(nav, options, &rng);
    SCOPED_TRACE(seed);
    ExpectValidTour(nav, tour, options);
    EXPECT_GE(tour.stops.size(), 2u);
    for (const AgentPose& pose : tour.poses) ASSERT_GT(pose.xy.x(), 5.0);
  }
}

TEST(PlanTour, StopsAtMaxSteps) {
  const Environment environment = TwoRooms(/*doorway=*/true);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  TourOptions options;
  options.max_steps = 60;
  std::mt19937_64 rng(3);
  const Tour tour = PlanTour(nav, options, &rng);
  EXPECT_EQ(tour.poses.size(), 60u);
  ExpectValidTour(nav, tour, options);
}

TEST(PlanTour, UsesFewerCandidatesWhenAsked) {
  const Environment environment = TwoRooms(/*doorway=*/true);
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  TourOptions options;
  options.num_candidates = 1;
  std::mt19937_64 rng(8);
  const Tour tour = PlanTour(nav, options, &rng);
  ExpectValidTour(nav, tour, options);
  // One candidate is only the start: the tour is the look-around.
  EXPECT_EQ(tour.stops.size(), 1u);
  for (const AgentPose& pose : tour.poses) EXPECT_EQ(pose.xy, tour.poses.front().xy);
}

TEST(PlanTour, ThrowsWithoutCandidatesAndOnBadOptions) {
  Environment environment;
  AddBoxInstance(&environment.scene, {0.75, 0.75, -0.05}, {1.5, 1.5, 0.1});
  const NavigationMap nav(environment.scene, environment, NavigationOptions());
  std::mt19937_64 rng(1);
  EXPECT_THROW(PlanTour(nav, TourOptions(), &rng), Error);

  const Environment rooms = TwoRooms(/*doorway=*/true);
  const NavigationMap rooms_nav(rooms.scene, rooms, NavigationOptions());
  TourOptions options;
  options.turn_min_degrees = 20.0;
  EXPECT_THROW(PlanTour(rooms_nav, options, &rng), OptionsError);
  options = TourOptions();
  options.path_clearance = 0.9;
  EXPECT_THROW(PlanTour(rooms_nav, options, &rng), OptionsError);
  options = TourOptions();
  options.min_hop = 0.1;
  EXPECT_THROW(PlanTour(rooms_nav, options, &rng), OptionsError);
}

}  // namespace
}  // namespace smnet::sim

#include "sim/tour.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "common/box3.h"
#include "common/error.h"
#include "sim/sampling.h"
#include "common/options.h"

namespace smnet::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Headings closer than this count as equal, radians; it only absorbs round-off.
constexpr double kHeadingEpsilon = 1e-9;


size_t UniformIndex(std::mt19937_64* rng, size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(*rng); }

double Bearing(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  return std::atan2(to.y() - from.y(), to.x() - from.x());
}

bool Allowed(const NavigationMap& nav, const Eigen::Vector2d& xy, double min_clearance) {
  int ix = 0, iy = 0;
  return nav.CellOf(xy, &ix, &iy) && nav.IsFloor(ix, iy) && nav.Clearance(ix, iy) >= min_clearance;
}

double ClearanceAt(const NavigationMap& nav, const Eigen::Vector2d& xy) {
  int ix = 0, iy = 0;
  return nav.CellOf(xy, &ix, &iy) ? nav.Clearance(ix, iy) : 0.0;
}

// True when every sample of the segment a-b, a quarter cell apart, lies on an allowed cell.
bool LineOfSight(const NavigationMap& nav, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double min_clearance) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (0.25 * nav.cell_size()))));
  for (int s = 0; s <= n; ++s) {
    if (!Allowed(nav, a + (b - a) * (double(s) / n), min_clearance)) return false;
  }
  return true;
}

// Greedy line-of-sight shortcutting of a grid path: from each kept point, jump to the farthest
// following point still in sight.
std::vector<Eigen::Vector2d> SmoothPath(const NavigationMap& nav, const std::vector<Eigen::Vector2d>& path,
                                        double min_clearance) {
  std::vector<Eigen::Vector2d> smooth = {path.front()};
  size_t anchor = 0;
  while (anchor + 1 < path.size()) {
    size_t next = anchor + 1;
    while (next + 1 < path.size() && LineOfSight(nav, path[anchor], path[next + 1], min_clearance)) ++next;
    smooth.push_back(path[next]);
    anchor = next;
  }
  return smooth;
}

// The agent: emits one pose per action until the tour has max_steps poses.
class Agent {
 public:
  Agent(const TourOptions& options, std::mt19937_64* rng, Tour* tour) : options_(options), rng_(rng), tour_(tour) {}

  bool full() const { return tour_->poses.size() >= static_cast<size_t>(options_.max_steps); }
  const AgentPose& pose() const { return pose_; }

  void Start(const Eigen::Vector2d& xy, double heading) {
    pose_.xy = xy;
    pose_.heading = heading;
    Emit();
  }

  // Turns in place by `angle` radians (signed, any size) in random increments, the last one smaller
  // so that the heading lands exactly on the target.
  void Turn(double angle) {
    const double target = WrapAngle(pose_.heading + angle);
    const double sign = angle < 0.0 ? -1.0 : 1.0;
    const double lo = options_.turn_min_degrees * kPi / 180.0, hi = options_.turn_max_degrees * kPi / 180.0;
    double remaining = std::abs(angle);
    while (remaining > kHeadingEpsilon && !full()) {
      const double increment = lo < hi ? Uniform(rng_, lo, hi) : lo;
      if (increment >= remaining) {
        pose_.heading = target;
        remaining = 0.0;
      } else {
        pose_.heading = WrapAngle(pose_.heading + sign * increment);
        remaining -= increment;
      }
      Emit();
    }
  }

  void TurnTo(double heading) { Turn(WrapAngle(heading - pose_.heading)); }

  // Moves the last pose by round-off only, onto `xy`.
  void SnapTo(const Eigen::Vector2d& xy) {
    pose_.xy = xy;
    tour_->poses.back().xy = xy;
  }

  void Forward() {
    if (full()) return;
    pose_.xy += options_.step_forward * Eigen::Vector2d(std::cos(pose_.heading), std::sin(pose_.heading));
    Emit();
  }

 private:
  void Emit() {
    if (!full()) tour_->poses.push_back(pose_);
  }

  const TourOptions& options_;
  std::mt19937_64* rng_;
  Tour* tour_;
  AgentPose pose_;
};

// Walks the polyline `waypoints` (from the agent's position to the goal) with steps whose ends lie
// on the polyline, then lands exactly on the goal with two steps of an isosceles triangle.
void Walk(const NavigationMap& nav, const std::vector<Eigen::Vector2d>& waypoints, double step, Agent* agent) {
  const Eigen::Vector2d& goal = waypoints.back();
  size_t segment = 0;
  // The agent's place on the polyline: on the segment from waypoints[segment] to waypoints[segment + 1].
  Eigen::Vector2d on_path = waypoints.front();
  while (!agent->full()) {
    const Eigen::Vector2d p = agent->pose().xy;
    const double remaining = (goal - p).norm();
    if (remaining <= 2.0 * step) {
      if (remaining > 1e-9) {
        // The apex of the isosceles triangle on p-goal with legs of one step, on the clearer side.
        const Eigen::Vector2d mid = 0.5 * (p + goal);
        const Eigen::Vector2d across = Eigen::Vector2d(-(goal - p).y(), (goal - p).x()) / remaining;
        const double height = std::sqrt(std::max(0.0, step * step - 0.25 * remaining * remaining));
        const Eigen::Vector2d left = mid + height * across, right = mid - height * across;
        const Eigen::Vector2d apex = ClearanceAt(nav, left) >= ClearanceAt(nav, right) ? left : right;
        agent->TurnTo(Bearing(p, apex));
        agent->Forward();
        agent->TurnTo(Bearing(agent->pose().xy, goal));
        agent->Forward();
      }
      return;
    }
    // The first point ahead on the polyline one step from p; the polyline leaves the circle of
    // radius `step` around p before the goal since the goal is more than two steps away.
    Eigen::Vector2d next = on_path;
    while (segment + 1 < waypoints.size()) {
      const Eigen::Vector2d& end = waypoints[segment + 1];
      if ((end - p).norm() >= step) {
        const Eigen::Vector2d d = end - on_path, f = on_path - p;
        const double a = d.squaredNorm(), b = f.dot(d), c = f.squaredNorm() - step * step;
        const double t = std::clamp((-b + std::sqrt(std::max(0.0, b * b - a * c))) / a, 0.0, 1.0);
        next = on_path + t * d;
        break;
      }
      on_path = end;
      ++segment;
    }
    on_path = next;
    agent->TurnTo(Bearing(p, next));
    agent->Forward();
  }
}

}  // namespace

void TourOptions::Check() const {
  CheckOptionRange("TourOptions", "num_candidates", num_candidates, 1, 10000000);
  CheckOptionRange("TourOptions", "path_clearance", path_clearance, 0.0, 100.0);
  CheckOptionRange("TourOptions", "step_forward", step_forward, 0.01, 10.0);
  CheckOptionRange("TourOptions", "min_clearance", min_clearance, path_clearance + step_forward, 100.0);
  CheckOptionRange("TourOptions", "min_hop", min_hop, step_forward, 1000.0);
  CheckOptionRange("TourOptions", "turn_min_degrees", turn_min_degrees, 0.1, 180.0);
  CheckOptionRange("TourOptions", "turn_max_degrees", turn_max_degrees, turn_min_degrees, 180.0);
  CheckOptionRange("TourOptions", "max_steps", max_steps, 1, 100000000);
}

void ReadOptions(const OptionsNode& node, TourOptions* options) {
  node.Get("num_candidates", &options->num_candidates);
  node.Get("min_clearance", &options->min_clearance);
  node.Get("min_hop", &options->min_hop);
  node.Get("path_clearance", &options->path_clearance);
  node.Get("step_forward", &options->step_forward);
  node.Get("turn_min_degrees", &options->turn_min_degrees);
  node.Get("turn_max_degrees", &options->turn_max_degrees);
  node.Get("max_steps", &options->max_steps);
}

Tour PlanTour(const NavigationMap& nav, const TourOptions& options, std::mt19937_64* rng) {
  options.Check();
  std::vector<Eigen::Vector2d> candidates;
  for (int iy = 0; iy < nav.ny(); ++iy) {
    for (int ix = 0; ix < nav.nx(); ++ix) {
      if (nav.IsFloor(ix, iy) && nav.Clearance(ix, iy) >= options.min_clearance) {
        candidates.push_back(nav.CellCenter(ix, iy));
      }
    }
  }
  if (candidates.empty()) {
    throw Error("PlanTour: no floor cell is at least " + std::to_string(options.min_clearance) +
                " m from an obstacle");
  }
  // A uniform sample without replacement (partial Fisher-Yates).
  const size_t num_candidates = std::min(candidates.size(), static_cast<size_t>(options.num_candidates));
  for (size_t i = 0; i < num_candidates; ++i) {
    std::swap(candidates[i], candidates[i + UniformIndex(rng, candidates.size() - i)]);
  }
  candidates.resize(num_candidates);

  // The tour runs in the part of the floor (connected at path_clearance) that holds the most
  // candidates: the others could never be reached from there, and a start in a pocket walled in by
  // objects would see almost nothing.
  const auto cell_index = [&](const Eigen::Vector2d& c) {
    int ix = 0, iy = 0;
    SMNET_CHECK(nav.CellOf(c, &ix, &iy));
    return size_t(iy) * nav.nx() + ix;
  };
  std::vector<bool> grouped(candidates.size(), false), largest;
  size_t largest_size = 0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (grouped[i]) continue;
    std::vector<bool> reachable = nav.ReachableFrom(candidates[i], options.path_clearance);
    size_t size = 0;
    for (size_t j = i; j < candidates.size(); ++j) {
      if (reachable[cell_index(candidates[j])]) {
        grouped[j] = true;
        ++size;
      }
    }
    if (size > largest_size) {
      largest_size = size;
      largest = std::move(reachable);
    }
  }
  candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                  [&](const Eigen::Vector2d& c) { return !largest[cell_index(c)]; }),
                   candidates.end());

  Tour tour;
  Agent agent(options, rng, &tour);
  Eigen::Vector2d current = candidates[UniformIndex(rng, candidates.size())];
  agent.Start(current, Uniform(rng, -kPi, kPi));
  tour.stops.push_back(0);
  agent.Turn(2.0 * kPi);

  while (!agent.full()) {
    candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                    [&](const Eigen::Vector2d& c) { return (c - current).norm() < options.min_hop; }),
                     candidates.end());
    if (candidates.empty()) break;
    const Eigen::Vector2d goal = *std::min_element(
        candidates.begin(), candidates.end(), [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
          return (a - current).squaredNorm() < (b - current).squaredNorm();
        });
    // Candidates are cell centres, so the grid path starts at `current` and ends at `goal` exactly.
    const std::vector<Eigen::Vector2d> path = nav.ShortestPath(current, goal, options.path_clearance);
    SMNET_CHECK_MSG(!path.empty(), "PlanTour: a candidate reachable by flood fill has no shortest path");
    Walk(nav, SmoothPath(nav, path, options.path_clearance), options.step_forward, &agent);
    // A leg cut short by max_steps ends the tour before its stop.
    if ((tour.poses.back().xy - goal).norm() > 1e-6) break;
    agent.SnapTo(goal);
    tour.stops.push_back(tour.poses.size() - 1);
    current = goal;
  }

  for (size_t i = 0; i < tour.poses.size(); ++i) {
    const Eigen::Vector2d& xy = tour.poses[i].xy;
    SMNET_CHECK_MSG(Allowed(nav, xy, options.path_clearance - nav.cell_size() - 1e-6),
                    "PlanTour: pose " + std::to_string(i) + " at (" + std::to_string(xy.x()) + ", " +
                        std::to_string(xy.y()) + ") is off the clear floor");
  }
  return tour;
}

}  // namespace smnet::sim

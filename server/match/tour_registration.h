// Verified alignment of two tours of one place (beyond the paper): the gravity-aligned b_from_a (yaw about
// +z, then a translation) that maps tour A's frame onto tour B's, found from the tours' static structure at
// any yaw and any translation, and accepted only when that structure agrees with it. A transform proposed
// by the objects is verified the same way and competes with the structure's own hypotheses.
//
// The method, on each tour's structure in plan view (TourGeometry::structure(), one point per column that
// holds a vertical surface):
//   1. yaw hypotheses: the peaks of the circular correlation of the two tours' histograms of wall
//      directions (each direction from the principal axis of the structure around a point), each peak taken
//      at psi and psi + pi;
//   2. translation hypotheses per yaw: the peaks of the cross-correlation of the two structure images on a
//      coarse grid, by FFT; z from the difference of the floor heights;
//   3. the best supported hypotheses (within a coarse cell), and the objects' proposal, polished by a grid
//      search and refined by point-to-line ICP in plan view, coarse to fine;
//   4. each scored by its support: of A's structure points that land where B saw anything, the fraction
//      within inlier_distance_m of B's structure, and the same from B to A; the smaller of the two counts.
// The best supported hypothesis is accepted when its support reaches min_inlier_fraction over enough shared
// area, and no hypothesis that differs from it is nearly as well supported (then the tours are ambiguous
// and reported not aligned, unless the best one is the objects'). The cost is linear in the points plus a
// few FFTs: tens of milliseconds for two 2M-point tours once their TourGeometry is built.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/options.h"
#include "common/rigid_transform.h"
#include "server/match/tour_geometry.h"

namespace smnet::match {

struct TourRegistrationOptions {
  // Cells of the translation search by FFT, metres: a hypothesis lands within about one of the truth.
  double coarse_cell_m = 0.2;
  // Yaw peaks kept from the direction histograms (each tried at psi and psi + pi), and translation peaks
  // kept per yaw: the correlation favours placements that overlap much structure, and a tour that saw
  // part of the other's ranks its true placement low (6th of 8 on a test episode).
  int yaw_peaks = 4;
  int translation_peaks = 8;
  // Of those, the ones best supported within a coarse cell are refined (the objects' proposal always is);
  // each costs a grid search and ICP, about 10 ms for a 2M-point tour.
  int refine_hypotheses = 16;
  // Radius around a structure point of the principal-axis estimate of its wall direction, metres.
  double direction_radius_m = 0.25;
  // A structure point counts as supported within this distance of the other tour's structure, metres; ICP
  // narrows its correspondences from 4 times this to this.
  double inlier_distance_m = 0.1;
  // ICP iterations per stage of the coarse-to-fine schedule (three stages).
  int icp_iterations = 15;
  // At most this many structure points per tour enter ICP and the support (evenly strided).
  int max_points = 6000;
  // Least support of an accepted transform (fraction of the shared structure within inlier_distance_m).
  double min_inlier_fraction = 0.5;
  // Least share of one tour's structure that lands where the other tour saw anything: less, and the tours
  // have too little in common to be aligned.
  double min_overlap_fraction = 0.2;
  // A structure hypothesis is ambiguous when another one, at least 5 degrees or 0.5 m away, reaches its
  // support minus this.
  double ambiguity_margin = 0.03;
  // The objects' proposal is preferred to the best structure hypothesis when its support is within this of it.
  double prefer_objects_margin = 0.05;

  // Throws OptionsError naming the field that is out of range.
  void Check() const;
};
// Reads the fields above under their names.
void ReadOptions(const OptionsNode& node, TourRegistrationOptions* options);

struct TourRegistrationResult {
  enum class Source { kNone, kObjects, kStructure };
  bool ok = false;
  // Points in A's frame to B's; identity when !ok.
  Yaw3d b_from_a;
  Source source = Source::kNone;
  // Support of b_from_a (see the method), and the share of the smaller tour's structure in the shared area.
  double inlier_fraction = 0.0;
  double overlap_fraction = 0.0;
  // Support of the best hypothesis that differs from b_from_a; 0 when there is none.
  double runner_up_fraction = 0.0;
  // Support of the objects' proposal after refinement; NaN when there was none.
  double objects_fraction = 0.0;
  int hypotheses = 0;
  // Why !ok, when it is not.
  std::string failure;

  // One line: the transform (yaw in degrees, translation in metres) and its support, or why it failed.
  std::string BriefReport() const;
};

// Registers two tours; keeps references to both geometries, which must outlive it. Thread-compatible.
class TourRegistration {
 public:
  // Throws OptionsError for bad options.
  TourRegistration(const TourGeometry& a, const TourGeometry& b, const TourRegistrationOptions& options);
  ~TourRegistration();
  TourRegistration(TourRegistration&&) noexcept;
  TourRegistration& operator=(TourRegistration&&) noexcept;

  // The verified b_from_a, given the objects' proposal when they agreed on one.
  TourRegistrationResult Align(const std::optional<Yaw3d>& objects_b_from_a) const;
  // `b_from_a` refined by ICP and its support; ok when it is supported, whatever the other hypotheses.
  TourRegistrationResult Verify(const Yaw3d& b_from_a) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet::match

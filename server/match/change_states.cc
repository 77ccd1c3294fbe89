#include "server/match/change_states.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/box_iou.h"
#include "common/error.h"
#include "common/hungarian.h"
#include "common/options.h"

namespace smnet::match {
namespace {

std::vector<Detection> Subset(const std::vector<Detection>& all, const std::vector<int>& indices) {
  std::vector<Detection> subset;
  subset.reserve(indices.size());
  for (const int i : indices) subset.push_back(all[static_cast<size_t>(i)]);
  return subset;
}

// What an object looks like in its own tour: its box's extents and the mean colour of its points.
struct ObjectLook {
  Eigen::Vector3d size;
  Eigen::Vector3d mean_rgb;
  bool has_color = false;
};

ObjectLook LookOf(const Box3& box, const TourGeometry& own, const EvidenceOptions& evidence) {
  const BoxContents contents = own.Contents(RaisedBottom(box, evidence.support_clearance_m), 0.0);
  ObjectLook look;
  // Footprint extents sorted, so that a turned object compares with itself; then the height.
  look.size << std::max(box.size.x(), box.size.y()), std::min(box.size.x(), box.size.y()), box.size.z();
  look.mean_rgb = contents.mean_rgb;
  look.has_color = own.has_colors() && contents.points > 0;
  return look;
}

// Whether two looks may be one object: their extents within reid_max_size_ratio and their mean colours in
// chromaticity and brightness (ChangeOptions), each tolerance widened by `widening` (ratios raised to it,
// the chroma distance multiplied by it); the colours agree when either has none. The brightness is floored
// at 30 (0-765), so that the chromaticity of a near-black object is not its sensor noise.
bool LooksAgree(const ObjectLook& x, const ObjectLook& y, double widening, const ChangeOptions& options) {
  const double size_ratio = (x.size.array() / y.size.array()).max(y.size.array() / x.size.array()).maxCoeff();
  if (size_ratio > std::pow(options.reid_max_size_ratio, widening)) return false;
  if (!x.has_color || !y.has_color) return true;
  constexpr double kMinBrightness = 30.0;
  const double bx = std::max(x.mean_rgb.sum(), kMinBrightness), by = std::max(y.mean_rgb.sum(), kMinBrightness);
  const double chroma_distance = (x.mean_rgb / bx - y.mean_rgb / by).norm();
  return chroma_distance <= options.reid_max_chroma_distance * widening &&
         std::max(bx / by, by / bx) <= std::pow(options.reid_max_brightness_ratio, widening);
}

// Whether `x` and `y` may be one object by their labels (ChangeOptions::reid_same_label and
// reid_other_label_probability).
bool LabelsAgree(const Detection& x, const Detection& y, const ChangeOptions& options) {
  if (!options.reid_same_label || x.label == y.label) return true;
  if (options.reid_other_label_probability <= 0.0) return false;
  auto probability = [](const Detection& d, int label) {
    return label >= 0 && static_cast<size_t>(label) < d.class_probabilities.size()
               ? static_cast<double>(d.class_probabilities[static_cast<size_t>(label)])
               : 0.0;
  };
  return std::max(probability(x, y.label), probability(y, x.label)) >= options.reid_other_label_probability;
}

// Steps 5 and 6: what left A and what appeared in B, one to one by the matcher's scores (the
// Hungarian method on their sum) among the pairs whose labels (LabelsAgree), sizes and colours agree
// (LooksAgree, widened for the pairs the matcher is sure of) and whose score reaches reid_min_score.
std::vector<std::pair<int, int>> AssignLeftToAppeared(const std::vector<Detection>& left,
                                                      const std::vector<ObjectLook>& left_looks,
                                                      const std::vector<Detection>& appeared,
                                                      const std::vector<ObjectLook>& appeared_looks,
                                                      const Reidentifier& reidentify, const ChangeOptions& options) {
  std::vector<std::pair<int, int>> pairs;
  if (left.empty() || appeared.empty()) return pairs;
  const MatchResult match = reidentify(left, appeared);
  match.Check(static_cast<int>(left.size()), static_cast<int>(appeared.size()));
  auto allowed = [&](Eigen::Index i, Eigen::Index j) {
    const double score = match.scores(i, j);
    const double widening = score >= options.reid_sure_score ? options.reid_sure_widening : 1.0;
    return score >= options.reid_min_score &&
           LooksAgree(left_looks[static_cast<size_t>(i)], appeared_looks[static_cast<size_t>(j)], widening,
                      options) &&
           LabelsAgree(left[static_cast<size_t>(i)], appeared[static_cast<size_t>(j)], options);
  };
  // A pair that is not allowed costs more than every allowed pair together gains, so the assignment takes
  // one only where nothing allowed is left, and it is dropped below.
  const double span = match.scores.maxCoeff() - match.scores.minCoeff() + 1.0;
  const double forbidden = span * static_cast<double>(std::min(left.size(), appeared.size()) + 1);
  Eigen::MatrixXd cost(match.scores.rows(), match.scores.cols());
  for (Eigen::Index i = 0; i < cost.rows(); ++i) {
    for (Eigen::Index j = 0; j < cost.cols(); ++j) cost(i, j) = allowed(i, j) ? -match.scores(i, j) : forbidden;
  }
  const std::vector<int> assignment = SolveAssignment(cost);
  for (size_t i = 0; i < assignment.size(); ++i) {
    const Eigen::Index row = static_cast<Eigen::Index>(i);
    if (assignment[i] >= 0 && allowed(row, assignment[i])) pairs.emplace_back(static_cast<int>(i), assignment[i]);
  }
  return pairs;
}

}  // namespace

const char* ChangeBasisName(ChangeBasis basis) {
  switch (basis) {
    case ChangeBasis::kInPlace: return "in place";
    case ChangeBasis::kStillThere: return "still there";
    case ChangeBasis::kNotSeen: return "not seen";
    case ChangeBasis::kReidentified: return "re-identified";
    case ChangeBasis::kGone: return "gone";
    case ChangeBasis::kAppeared: return "appeared";
    case ChangeBasis::kUnaligned: return "unaligned";
  }
  return "unknown";
}

std::string ChangeBasisKey(ChangeBasis basis) {
  std::string key = ChangeBasisName(basis);
  key.erase(std::remove(key.begin(), key.end(), '-'), key.end());
  std::replace(key.begin(), key.end(), ' ', '_');
  return key;
}

int ChangeConfidence::Band(double score) const {
  return static_cast<int>(std::upper_bound(score_edges.begin(), score_edges.end(), score) - score_edges.begin());
}

double ChangeConfidence::Of(ChangeBasis basis, double score) const {
  return by_basis[static_cast<size_t>(basis)][static_cast<size_t>(Band(score))];
}

void ChangeConfidence::Check() const {
  for (size_t e = 0; e < score_edges.size(); ++e) {
    if (!(score_edges[e] > 0.0 && score_edges[e] < 1.0) || (e > 0 && !(score_edges[e] > score_edges[e - 1]))) {
      throw OptionsError("ChangeConfidence.score_edges[" + std::to_string(e) + "] = " + std::to_string(score_edges[e]) +
                         ": the edges must ascend strictly within (0, 1)");
    }
  }
  for (int k = 0; k < kNumChangeBases; ++k) {
    const std::string key = ChangeBasisKey(static_cast<ChangeBasis>(k));
    const std::vector<double>& values = by_basis[static_cast<size_t>(k)];
    if (values.size() != score_edges.size() + 1) {
      throw OptionsError("ChangeConfidence." + key + ": " + std::to_string(values.size()) + " values for " +
                         std::to_string(score_edges.size() + 1) + " score bands (score_edges + 1)");
    }
    for (const double v : values) CheckOptionRange("ChangeConfidence", key.c_str(), v, 0.0, 1.0);
  }
}

void ReadOptions(const OptionsNode& node, ChangeConfidence* options) {
  node.Get("score_edges", &options->score_edges);
  for (int k = 0; k < kNumChangeBases; ++k) {
    std::vector<double>& values = options->by_basis[static_cast<size_t>(k)];
    node.Get(ChangeBasisKey(static_cast<ChangeBasis>(k)), &values);
    // A basis the file does not give keeps its one value for every band.
    if (!node.Has(ChangeBasisKey(static_cast<ChangeBasis>(k))) && values.size() == 1) {
      values.assign(options->score_edges.size() + 1, values[0]);
    }
  }
}

void ChangeOptions::Check() const {
  CheckOptionPositive("ChangeOptions", "moved_threshold_m", moved_threshold_m);
  CheckOptionRange("ChangeOptions", "static_pair_iou", static_pair_iou, 0.0, 1.0);
  CheckOptionRange("ChangeOptions", "in_place_distance_m", in_place_distance_m, 0.0, 5.0);
  CheckOptionRange("ChangeOptions", "reid_min_score", reid_min_score, -1e6, 1e6);
  CheckOptionRange("ChangeOptions", "candidate_min_match_score", candidate_min_match_score, -1e6, 1e6);
  CheckOptionRange("ChangeOptions", "reid_other_label_probability", reid_other_label_probability, 0.0, 1.0);
  CheckOptionRange("ChangeOptions", "reid_max_size_ratio", reid_max_size_ratio, 1.0, 100.0);
  CheckOptionRange("ChangeOptions", "reid_max_chroma_distance", reid_max_chroma_distance, 0.0, 2.0);
  CheckOptionRange("ChangeOptions", "reid_max_brightness_ratio", reid_max_brightness_ratio, 1.0, 100.0);
  CheckOptionRange("ChangeOptions", "reid_sure_score", reid_sure_score, -1e6, 1e6);
  CheckOptionRange("ChangeOptions", "reid_sure_widening", reid_sure_widening, 1.0, 10.0);
  evidence.Check();
  confidence.Check();
}

void ReadOptions(const OptionsNode& node, ChangeOptions* options) {
  node.Get("moved_threshold_m", &options->moved_threshold_m);
  node.Get("static_pair_iou", &options->static_pair_iou);
  node.Get("in_place_distance_m", &options->in_place_distance_m);
  node.Get("reid_same_label", &options->reid_same_label);
  node.Get("reid_other_label_probability", &options->reid_other_label_probability);
  node.Get("reid_not_seen", &options->reid_not_seen);
  node.Get("reid_min_score", &options->reid_min_score);
  node.Get("reid_max_size_ratio", &options->reid_max_size_ratio);
  node.Get("reid_max_chroma_distance", &options->reid_max_chroma_distance);
  node.Get("reid_max_brightness_ratio", &options->reid_max_brightness_ratio);
  node.Get("reid_sure_score", &options->reid_sure_score);
  node.Get("reid_sure_widening", &options->reid_sure_widening);
  node.Get("drop_single_static", &options->drop_single_static);
  node.Get("pair_candidates", &options->pair_candidates);
  node.Get("candidate_min_match_score", &options->candidate_min_match_score);
  if (node.Has("evidence")) LoadOptions(node.Child("evidence"), &options->evidence);
  if (node.Has("confidence")) LoadOptions(node.Child("confidence"), &options->confidence);
}

void ChangeStepOptions::Check() const {
  geometry.Check();
  alignment.Check();
  registration.Check();
  change.Check();
}

std::vector<ObjectChange> ClassifyChanges(const std::vector<Box3>& boxes_a, const std::vector<Box3>& boxes_b,
                                          const MatchResult& match, const Yaw3d& b_from_a,
                                          const ChangeOptions& options) {
  options.Check();
  match.Check(static_cast<int>(boxes_a.size()), static_cast<int>(boxes_b.size()));
  std::vector<ObjectChange> changes;
  changes.reserve(match.pairs.size() + match.unmatched_a.size() + match.unmatched_b.size());
  for (const auto& [i, j] : match.pairs) {
    ObjectChange change;
    change.index_a = i;
    change.index_b = j;
    change.basis = ChangeBasis::kReidentified;
    change.displacement = boxes_b[static_cast<size_t>(j)].center - b_from_a * boxes_a[static_cast<size_t>(i)].center;
    change.state =
        change.displacement.norm() > options.moved_threshold_m ? ObjectState::kMoved : ObjectState::kUnchanged;
    changes.push_back(change);
  }
  for (const int i : match.unmatched_a) {
    ObjectChange change;
    change.index_a = i;
    change.state = ObjectState::kRemoved;
    change.basis = ChangeBasis::kGone;
    changes.push_back(change);
  }
  for (const int j : match.unmatched_b) {
    ObjectChange change;
    change.index_b = j;
    change.state = ObjectState::kAdded;
    change.basis = ChangeBasis::kAppeared;
    changes.push_back(change);
  }
  return changes;
}

std::vector<std::pair<int, int>> PairInPlace(const std::vector<Detection>& a, const std::vector<Detection>& b,
                                             const Yaw3d& b_from_a, const ChangeOptions& options) {
  options.Check();
  struct Candidate {
    double iou, distance;
    int i, j;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < a.size(); ++i) {
    const Box3 carried = b_from_a.Apply(a[i].box);
    for (size_t j = 0; j < b.size(); ++j) {
      const double distance = (carried.center - b[j].box.center).head<2>().norm();
      const double iou = BoxIoU3D(carried, b[j].box);
      const bool close = a[i].label == b[j].label && distance <= options.in_place_distance_m;
      if ((options.static_pair_iou > 0.0 && iou >= options.static_pair_iou) || close) {
        candidates.push_back({iou >= options.static_pair_iou ? iou : 0.0, distance, static_cast<int>(i),
                              static_cast<int>(j)});
      }
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
    return x.iou != y.iou ? x.iou > y.iou : x.distance < y.distance;
  });
  std::vector<char> used_a(a.size(), 0), used_b(b.size(), 0);
  std::vector<std::pair<int, int>> pairs;
  for (const Candidate& c : candidates) {
    if (used_a[static_cast<size_t>(c.i)] || used_b[static_cast<size_t>(c.j)]) continue;
    used_a[static_cast<size_t>(c.i)] = used_b[static_cast<size_t>(c.j)] = 1;
    pairs.emplace_back(c.i, c.j);
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

TourChanges DetectChanges(const std::vector<Detection>& a, const std::vector<Detection>& b,
                          const Reidentifier& reidentify, const TourGeometry* geometry_a,
                          const TourGeometry* geometry_b, const ChangeStepOptions& options,
                          const std::vector<Detection>& candidates_a, const std::vector<Detection>& candidates_b) {
  options.Check();
  const ChangeOptions& change = options.change;
  const int num_a = static_cast<int>(a.size()), num_b = static_cast<int>(b.size());
  // A change's index names a detection, or past the detections a candidate (ObjectChange).
  auto object_a = [&](int i) -> const Detection& {
    return i < num_a ? a[static_cast<size_t>(i)] : candidates_a[static_cast<size_t>(i - num_a)];
  };
  auto object_b = [&](int j) -> const Detection& {
    return j < num_b ? b[static_cast<size_t>(j)] : candidates_b[static_cast<size_t>(j - num_b)];
  };
  TourChanges out;
  auto add = [&](int i, int j, ObjectState state, ChangeBasis basis) {
    ObjectChange c;
    c.index_a = i;
    c.index_b = j;
    c.state = state;
    c.basis = basis;
    if (i >= 0 && j >= 0) c.displacement = object_b(j).box.center - out.b_from_a * object_a(i).box.center;
    c.score = std::min(i >= 0 ? object_a(i).score : 1.0, j >= 0 ? object_b(j).score : 1.0);
    c.confidence = change.confidence.Of(basis, c.score);
    out.changes.push_back(c);
  };
  // Step 5's matcher on a subset, its pairs restricted to labels that agree; indices are the subsets' own.
  auto match_subsets = [&](const std::vector<int>& ia, const std::vector<int>& ib) {
    std::vector<std::pair<int, int>> pairs;
    if (ia.empty() || ib.empty()) return pairs;
    const MatchResult match = reidentify(Subset(a, ia), Subset(b, ib));
    match.Check(static_cast<int>(ia.size()), static_cast<int>(ib.size()));
    for (const auto& [x, y] : match.pairs) {
      const Detection& da = a[static_cast<size_t>(ia[static_cast<size_t>(x)])];
      const Detection& db = b[static_cast<size_t>(ib[static_cast<size_t>(y)])];
      if (LabelsAgree(da, db, change)) pairs.emplace_back(x, y);
    }
    return pairs;
  };
  std::vector<int> all_a(static_cast<size_t>(num_a)), all_b(static_cast<size_t>(num_b));
  for (int i = 0; i < num_a; ++i) all_a[static_cast<size_t>(i)] = i;
  for (int j = 0; j < num_b; ++j) all_b[static_cast<size_t>(j)] = j;

  // 1. Align: the objects propose, the structure verifies.
  MatchResult first;
  if (num_a > 0 && num_b > 0) {
    first = reidentify(a, b);
    out.objects_alignment = AlignMatchedObjects(a, b, first, options.alignment);
  }
  if (geometry_a != nullptr && geometry_b != nullptr) {
    const TourRegistration registration(*geometry_a, *geometry_b, options.registration);
    std::optional<Yaw3d> proposal;
    if (out.objects_alignment.ok) proposal = out.objects_alignment.b_from_a;
    out.registration = registration.Align(proposal);
    out.aligned = out.registration.ok;
    if (out.aligned) out.b_from_a = out.registration.b_from_a;
  } else {
    out.registration.failure = "a tour's cloud is unknown";
  }
  if (!out.aligned) {
    // No shared frame: identities may still be linked, but no place can be compared.
    std::vector<char> paired_a(static_cast<size_t>(num_a), 0), paired_b(static_cast<size_t>(num_b), 0);
    for (const auto& [i, j] : match_subsets(all_a, all_b)) {
      paired_a[static_cast<size_t>(i)] = paired_b[static_cast<size_t>(j)] = 1;
      add(i, j, ObjectState::kUnobserved, ChangeBasis::kUnaligned);
      out.changes.back().displacement.setZero();
    }
    for (int i = 0; i < num_a; ++i) {
      if (!paired_a[static_cast<size_t>(i)]) add(i, -1, ObjectState::kUnobserved, ChangeBasis::kUnaligned);
    }
    for (int j = 0; j < num_b; ++j) {
      if (!paired_b[static_cast<size_t>(j)]) add(-1, j, ObjectState::kUnobserved, ChangeBasis::kUnaligned);
    }
    return out;
  }

  // 2. Look at every object's place in the other tour.
  const Yaw3d a_from_b = out.b_from_a.Inverse();
  for (const Detection& d : a) {
    out.evidence_a.push_back(LookAtPlace(d.box, *geometry_a, out.b_from_a.Apply(d.box), *geometry_b, change.evidence));
  }
  for (const Detection& d : b) {
    out.evidence_b.push_back(LookAtPlace(d.box, *geometry_b, a_from_b.Apply(d.box), *geometry_a, change.evidence));
  }

  // 3. Pair in place.
  std::vector<char> done_a(static_cast<size_t>(num_a), 0), done_b(static_cast<size_t>(num_b), 0);
  for (const auto& [i, j] : PairInPlace(a, b, out.b_from_a, change)) {
    done_a[static_cast<size_t>(i)] = done_b[static_cast<size_t>(j)] = 1;
    add(i, j, ObjectState::kUnchanged, ChangeBasis::kInPlace);
  }

  // 4. Sort the rest by what the other tour shows at their place; `index` is in A when `in_a`, else in B.
  std::vector<int> left, appeared, unseen_a, unseen_b;
  auto sort = [&](bool in_a, int index, const PlaceEvidence& evidence) {
    const int i = in_a ? index : -1, j = in_a ? -1 : index;
    switch (evidence.verdict) {
      case PlaceVerdict::kStillThere:
        if (change.drop_single_static) {
          (in_a ? out.dropped_a : out.dropped_b).push_back(index);
        } else {
          add(i, j, ObjectState::kUnchanged, ChangeBasis::kStillThere);
        }
        break;
      case PlaceVerdict::kNotSeen: (in_a ? unseen_a : unseen_b).push_back(index); break;
      case PlaceVerdict::kSeenEmpty: (in_a ? left : appeared).push_back(index); break;
    }
  };
  for (int i = 0; i < num_a; ++i) {
    if (!done_a[static_cast<size_t>(i)]) sort(true, i, out.evidence_a[static_cast<size_t>(i)]);
  }
  for (int j = 0; j < num_b; ++j) {
    if (!done_b[static_cast<size_t>(j)]) sort(false, j, out.evidence_b[static_cast<size_t>(j)]);
  }

  // 5. Re-identify what left against what appeared: the matcher on those two sets alone, one to one among
  // the pairs whose labels, sizes and colours agree. (Taking first the pairs that step 1's match of all
  // objects made, as before, skipped those tests and got fewer objects right: models/matchers.md.)
  std::vector<char> open_a(static_cast<size_t>(num_a), 0), open_b(static_cast<size_t>(num_b), 0);
  for (const int i : left) open_a[static_cast<size_t>(i)] = 1;
  for (const int j : appeared) open_b[static_cast<size_t>(j)] = 1;
  std::vector<std::pair<int, int>> reidentified;
  // Indices past the detections are candidates (step 6), which have no open flag.
  auto take = [&](int i, int j) {
    if (i < num_a) open_a[static_cast<size_t>(i)] = 0;
    if (j < num_b) open_b[static_cast<size_t>(j)] = 0;
    reidentified.emplace_back(i, j);
  };
  // The indices of `indices` still open.
  auto open_of = [](const std::vector<int>& indices, const std::vector<char>& open) {
    std::vector<int> kept;
    for (const int k : indices) {
      if (open[static_cast<size_t>(k)]) kept.push_back(k);
    }
    return kept;
  };
  auto looks = [&](const std::vector<Detection>& objects, const std::vector<int>& indices, const TourGeometry& own) {
    std::vector<ObjectLook> out_looks;
    for (const int k : indices) out_looks.push_back(LookOf(objects[static_cast<size_t>(k)].box, own, change.evidence));
    return out_looks;
  };
  const std::vector<std::pair<int, int>> assigned =
      AssignLeftToAppeared(Subset(a, left), looks(a, left, *geometry_a), Subset(b, appeared),
                           looks(b, appeared, *geometry_b), reidentify, change);
  for (const auto& [x, y] : assigned) take(left[static_cast<size_t>(x)], appeared[static_cast<size_t>(y)]);
  // Then what is still left against what B has where A never looked, and what A has where B never looked
  // against what still appeared: a moved object whose one place the other tour did not see.
  std::vector<char> open_unseen_a(static_cast<size_t>(num_a), 0), open_unseen_b(static_cast<size_t>(num_b), 0);
  for (const int i : unseen_a) open_unseen_a[static_cast<size_t>(i)] = 1;
  for (const int j : unseen_b) open_unseen_b[static_cast<size_t>(j)] = 1;
  if (change.reid_not_seen) {
    const std::vector<int> left_now = open_of(left, open_a);
    for (const auto& [x, y] : AssignLeftToAppeared(Subset(a, left_now), looks(a, left_now, *geometry_a),
                                                   Subset(b, unseen_b), looks(b, unseen_b, *geometry_b),
                                                   reidentify, change)) {
      const int i = left_now[static_cast<size_t>(x)], j = unseen_b[static_cast<size_t>(y)];
      open_unseen_b[static_cast<size_t>(j)] = 0;
      take(i, j);
    }
    const std::vector<int> appeared_now = open_of(appeared, open_b);
    for (const auto& [x, y] : AssignLeftToAppeared(Subset(a, unseen_a), looks(a, unseen_a, *geometry_a),
                                                   Subset(b, appeared_now), looks(b, appeared_now, *geometry_b),
                                                   reidentify, change)) {
      const int i = unseen_a[static_cast<size_t>(x)], j = appeared_now[static_cast<size_t>(y)];
      open_unseen_a[static_cast<size_t>(i)] = 0;
      take(i, j);
    }
  }
  // 6. Complete a pair with the other tour's candidates: what is still left of A against B's candidates at
  // places A saw empty, then A's candidates at places B saw empty against what still appeared in B.
  if (change.pair_candidates) {
    ChangeOptions strict = change;
    strict.reid_min_score = std::max(change.reid_min_score, change.candidate_min_match_score);
    // The candidates whose place the other tour saw empty.
    auto seen_empty = [&](const std::vector<Detection>& candidates, const TourGeometry& own,
                          const Yaw3d& other_from_own, const TourGeometry& other) {
      std::vector<int> kept;
      for (size_t k = 0; k < candidates.size(); ++k) {
        const Box3& box = candidates[k].box;
        const PlaceEvidence evidence = LookAtPlace(box, own, other_from_own.Apply(box), other, change.evidence);
        if (evidence.verdict == PlaceVerdict::kSeenEmpty) kept.push_back(static_cast<int>(k));
      }
      return kept;
    };
    const std::vector<int> left_now = open_of(left, open_a);
    const std::vector<int> in_b = seen_empty(candidates_b, *geometry_b, a_from_b, *geometry_a);
    for (const auto& [x, y] : AssignLeftToAppeared(Subset(a, left_now), looks(a, left_now, *geometry_a),
                                                   Subset(candidates_b, in_b), looks(candidates_b, in_b, *geometry_b),
                                                   reidentify, strict)) {
      take(left_now[static_cast<size_t>(x)], num_b + in_b[static_cast<size_t>(y)]);
    }
    const std::vector<int> appeared_now = open_of(appeared, open_b);
    const std::vector<int> in_a = seen_empty(candidates_a, *geometry_a, out.b_from_a, *geometry_b);
    for (const auto& [x, y] : AssignLeftToAppeared(Subset(candidates_a, in_a), looks(candidates_a, in_a, *geometry_a),
                                                   Subset(b, appeared_now), looks(b, appeared_now, *geometry_b),
                                                   reidentify, strict)) {
      take(num_a + in_a[static_cast<size_t>(x)], appeared_now[static_cast<size_t>(y)]);
    }
  }
  for (const auto& [i, j] : reidentified) {
    const double distance = (object_b(j).box.center - out.b_from_a * object_a(i).box.center).norm();
    add(i, j, distance > change.moved_threshold_m ? ObjectState::kMoved : ObjectState::kUnchanged,
        ChangeBasis::kReidentified);
  }
  for (const int i : left) {
    if (open_a[static_cast<size_t>(i)]) add(i, -1, ObjectState::kRemoved, ChangeBasis::kGone);
  }
  for (const int j : appeared) {
    if (open_b[static_cast<size_t>(j)]) add(-1, j, ObjectState::kAdded, ChangeBasis::kAppeared);
  }
  for (const int i : unseen_a) {
    if (open_unseen_a[static_cast<size_t>(i)]) add(i, -1, ObjectState::kUnobserved, ChangeBasis::kNotSeen);
  }
  for (const int j : unseen_b) {
    if (open_unseen_b[static_cast<size_t>(j)]) add(-1, j, ObjectState::kUnobserved, ChangeBasis::kNotSeen);
  }
  return out;
}

}  // namespace smnet::match

#include "server/match/tools/report_truth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/box_iou.h"
#include "common/hungarian.h"

namespace smnet::match {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Ratio(int64_t numerator, int64_t denominator) {
  return denominator > 0 ? static_cast<double>(numerator) / static_cast<double>(denominator) : kNaN;
}

// The IoU of a report box with a true place, or -1 when either is absent.
double PlaceIoU(bool has_box, const Box3& box, bool has_place, const Box3& place) {
  return has_box && has_place ? BoxIoU3D(box, place) : -1.0;
}

// Whether a paired report object is right about `row`: its state is the true one and every place it
// reports is on the true place (a move needs both), or it says unobserved where that is right.
bool Agrees(const ReportAgreement::Row& row, const proto::ObjectChange& o, double min_iou) {
  if (o.state == ObjectState::kUnobserved) return row.unobserved_right;
  if (o.state != row.truth) return false;
  const bool before_ok = !o.has_before || row.iou_before >= min_iou;
  const bool after_ok = !o.has_after || row.iou_after >= min_iou;
  switch (row.truth) {
    case ObjectState::kMoved: return o.has_before && o.has_after && before_ok && after_ok;
    case ObjectState::kRemoved: return o.has_before && before_ok;
    case ObjectState::kAdded: return o.has_after && after_ok;
    default: return before_ok && after_ok;
  }
}

// The best IoU of either of a report object's places with `place`, 0 when none overlaps.
double BestPlaceIoU(const proto::ObjectChange& o, const Box3& place) {
  return std::max({0.0, PlaceIoU(o.has_before, o.before, true, place), PlaceIoU(o.has_after, o.after, true, place)});
}

// Why unpaired report object `o` is a phantom, against every true place of the episode (B's frame).
PhantomCause CauseOfPhantom(const proto::ObjectChange& o, const sim::Episode& episode, double min_iou) {
  double best_observed = 0.0, best_unobserved = 0.0;
  for (const sim::ObjectTruth& truth : episode.objects) {
    double best = 0.0;
    if (truth.in_a) best = std::max(best, BestPlaceIoU(o, episode.b_from_a.Apply(truth.box_a)));
    if (truth.in_b) best = std::max(best, BestPlaceIoU(o, truth.box_b));
    double& into = truth.observed_a || truth.observed_b ? best_observed : best_unobserved;
    into = std::max(into, best);
  }
  if (best_observed >= min_iou) return PhantomCause::kSecondReport;
  if (best_unobserved >= min_iou) return PhantomCause::kUnobservedObject;
  if (std::max(best_observed, best_unobserved) > 0.0) return PhantomCause::kMisplaced;
  return PhantomCause::kOnNothing;
}

// A Markdown table's header and rule: `first`, a column per object state, then `last`.
std::string StateColumnsHeader(const char* first, const char* last) {
  std::string header = std::string("| ") + first + " |";
  for (int s = 0; s < kNumObjectStates; ++s) header += std::string(" ") + ObjectStateName(static_cast<ObjectState>(s)) + " |";
  header += std::string(" ") + last + " |\n|---|";
  for (int s = 0; s <= kNumObjectStates; ++s) header += "---|";
  return header + "\n";
}

}  // namespace

const char* PhantomCauseName(PhantomCause cause) {
  switch (cause) {
    case PhantomCause::kNotPhantom: return "not a phantom";
    case PhantomCause::kSecondReport: return "second report";
    case PhantomCause::kUnobservedObject: return "unobserved object";
    case PhantomCause::kMisplaced: return "misplaced";
    case PhantomCause::kOnNothing: return "on nothing";
  }
  return "?";
}

int ReportAgreement::num_agree() const {
  return static_cast<int>(std::count_if(rows.begin(), rows.end(), [](const Row& row) { return row.agrees; }));
}

int ReportAgreement::num_phantoms() const {
  return static_cast<int>(std::count_if(reported.begin(), reported.end(), [](const Reported& r) { return r.phantom(); }));
}

double ReportAgreement::Fraction() const {
  return rows.empty() ? 0.0 : static_cast<double>(num_agree()) / static_cast<double>(rows.size());
}

std::array<double, kNumObjectStates> ReportAgreement::FractionByState() const {
  std::array<int64_t, kNumObjectStates> total{}, agree{};
  for (const Row& row : rows) {
    const size_t s = static_cast<size_t>(row.truth);
    ++total[s];
    agree[s] += row.agrees ? 1 : 0;
    if (row.unobserved_right) {
      const size_t u = static_cast<size_t>(ObjectState::kUnobserved);
      ++total[u];
      agree[u] += row.agrees ? 1 : 0;
    }
  }
  std::array<double, kNumObjectStates> fraction;
  for (size_t s = 0; s < fraction.size(); ++s) fraction[s] = Ratio(agree[s], total[s]);
  return fraction;
}

std::string ReportAgreement::Table() const {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-5s %-16s %-10s | %-5s %-10s %5s %5s %5s\n", "truth", "label", "state", "uid",
                "reported", "IoU A", "IoU B", "conf");
  out << line;
  for (const Row& row : rows) {
    if (row.found) {
      std::snprintf(line, sizeof(line), "%-5lld %-16s %-10s | %-5llu %-10s %5.2f %5.2f %5.2f %s\n",
                    static_cast<long long>(row.truth_uid), row.label.c_str(), ObjectStateName(row.truth),
                    static_cast<unsigned long long>(row.uid), ObjectStateName(row.reported), row.iou_before,
                    row.iou_after, row.confidence, row.agrees ? "" : "<- differs");
    } else {
      std::snprintf(line, sizeof(line), "%-5lld %-16s %-10s | %-5s %-10s %5s %5s %5s <- not found\n",
                    static_cast<long long>(row.truth_uid), row.label.c_str(), ObjectStateName(row.truth), "-", "-",
                    "-", "-", "-");
    }
    out << line;
  }
  out << "agreement: " << num_agree() << " of " << rows.size() << " observed objects";
  const std::array<double, kNumObjectStates> by_state = FractionByState();
  for (int s = 0; s < kNumObjectStates; ++s) {
    if (std::isnan(by_state[static_cast<size_t>(s)])) continue;
    std::snprintf(line, sizeof(line), "; %s %.0f%%", ObjectStateName(static_cast<ObjectState>(s)),
                  100.0 * by_state[static_cast<size_t>(s)]);
    out << line;
  }
  out << "; " << num_phantoms() << " of " << reported.size() << " reported objects match no true object\n";
  return out.str();
}

ReportAgreement CompareReportWithTruth(const proto::ChangeReport& report, const sim::Episode& episode,
                                       double min_iou) {
  ReportAgreement agreement;
  struct Place {
    bool in_a, in_b;
    Box3 a, b;  // both in B's frame
  };
  std::vector<Place> places;
  for (const sim::ObjectTruth& truth : episode.objects) {
    if (!(truth.observed_a || truth.observed_b)) continue;
    ReportAgreement::Row row;
    row.truth_uid = truth.uid;
    row.label = truth.label;
    row.truth = truth.state;
    row.unobserved_right = truth.has_place_seen && ((truth.observed_a && !truth.observed_b && !truth.place_seen_in_b) ||
                                                    (truth.observed_b && !truth.observed_a && !truth.place_seen_in_a));
    agreement.rows.push_back(row);
    places.push_back({truth.in_a, truth.in_b, truth.in_a ? episode.b_from_a.Apply(truth.box_a) : Box3(), truth.box_b});
  }
  const size_t n = places.size(), m = report.objects.size();
  Eigen::MatrixXd iou_before = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m), -1.0);
  Eigen::MatrixXd iou_after = iou_before;
  Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < m; ++j) {
      const proto::ObjectChange& o = report.objects[j];
      const Eigen::Index r = static_cast<Eigen::Index>(i), c = static_cast<Eigen::Index>(j);
      iou_before(r, c) = PlaceIoU(o.has_before, o.before, places[i].in_a, places[i].a);
      iou_after(r, c) = PlaceIoU(o.has_after, o.after, places[i].in_b, places[i].b);
      // A report object's place may be either of the object's (a removed object reported "before" only).
      const double best = std::max({iou_before(r, c), iou_after(r, c), PlaceIoU(o.has_after, o.after, places[i].in_a, places[i].a),
                                    PlaceIoU(o.has_before, o.before, places[i].in_b, places[i].b)});
      cost(r, c) = best >= min_iou ? -(std::max(0.0, iou_before(r, c)) + std::max(0.0, iou_after(r, c)) + best) : 0.0;
    }
  }
  const std::vector<int> assignment = SolveAssignment(cost);
  agreement.reported.resize(m);
  std::vector<char> paired(m, 0);
  for (size_t i = 0; i < n; ++i) {
    const int j = assignment[i];
    if (j < 0 || cost(static_cast<Eigen::Index>(i), j) >= 0.0) continue;
    ReportAgreement::Row& row = agreement.rows[i];
    const proto::ObjectChange& o = report.objects[static_cast<size_t>(j)];
    row.found = true;
    row.uid = o.uid;
    row.reported = o.state;
    row.confidence = o.confidence;
    row.iou_before = iou_before(static_cast<Eigen::Index>(i), j);
    row.iou_after = iou_after(static_cast<Eigen::Index>(i), j);
    row.agrees = Agrees(row, o, min_iou);
    paired[static_cast<size_t>(j)] = 1;
    agreement.reported[static_cast<size_t>(j)].right = row.agrees;
  }
  for (size_t j = 0; j < m; ++j) {
    ReportAgreement::Reported& r = agreement.reported[j];
    r.state = report.objects[j].state;
    r.confidence = report.objects[j].confidence;
    if (!paired[j]) r.cause = CauseOfPhantom(report.objects[j], episode, min_iou);
  }
  return agreement;
}

void ChangeScore::Add(const ReportAgreement& agreement) {
  ++episodes_;
  for (const ReportAgreement::Row& row : agreement.rows) {
    ++rows_;
    right_ += row.agrees ? 1 : 0;
    ++truth_total_[static_cast<size_t>(row.truth)];
    const ObjectState truth_row = row.unobserved_right ? ObjectState::kUnobserved : row.truth;
    ++confusion_[static_cast<size_t>(truth_row)][static_cast<size_t>(row.found ? static_cast<int>(row.reported) : kNotReportedColumn)];
    truth_right_[static_cast<size_t>(row.truth)] += row.agrees ? 1 : 0;
    if (row.unobserved_right) {
      ++truth_total_[static_cast<size_t>(ObjectState::kUnobserved)];
      truth_right_[static_cast<size_t>(ObjectState::kUnobserved)] += row.agrees ? 1 : 0;
    }
  }
  for (const ReportAgreement::Reported& r : agreement.reported) {
    ++reported_;
    ++phantom_causes_[static_cast<size_t>(r.cause)][static_cast<size_t>(r.state)];
    ++reported_total_[static_cast<size_t>(r.state)];
    reported_right_[static_cast<size_t>(r.state)] += r.right ? 1 : 0;
    const size_t bin = static_cast<size_t>(std::clamp(static_cast<int>(r.confidence * 10.0), 0, 9));
    ++bin_total_[bin];
    bin_right_[bin] += r.right ? 1 : 0;
    bin_confidence_[bin] += r.confidence;
    squared_error_ += (r.confidence - (r.right ? 1.0 : 0.0)) * (r.confidence - (r.right ? 1.0 : 0.0));
  }
}

double ChangeScore::Accuracy() const { return Ratio(right_, rows_); }
double ChangeScore::Precision(ObjectState state) const {
  return Ratio(reported_right_[static_cast<size_t>(state)], reported_total_[static_cast<size_t>(state)]);
}
double ChangeScore::Recall(ObjectState state) const {
  return Ratio(truth_right_[static_cast<size_t>(state)], truth_total_[static_cast<size_t>(state)]);
}
double ChangeScore::PhantomFraction() const {
  int64_t phantoms = 0;
  for (size_t c = 1; c < phantom_causes_.size(); ++c) {
    for (const int64_t n : phantom_causes_[c]) phantoms += n;
  }
  return Ratio(phantoms, reported_);
}

double ChangeScore::CalibrationError() const {
  double error = 0.0;
  for (size_t k = 0; k < bin_total_.size(); ++k) {
    if (bin_total_[k] == 0) continue;
    const double n = static_cast<double>(bin_total_[k]);
    error += std::abs(bin_confidence_[k] / n - static_cast<double>(bin_right_[k]) / n) * n;
  }
  return reported_ > 0 ? error / static_cast<double>(reported_) : kNaN;
}

double ChangeScore::BrierScore() const { return reported_ > 0 ? squared_error_ / static_cast<double>(reported_) : kNaN; }

std::string ChangeScore::Markdown(const std::string& title) const {
  std::ostringstream out;
  char line[256];
  out << "### " << title << "\n\n";
  std::snprintf(line, sizeof(line),
                "%d episodes, %lld observed objects, %lld reported. Object-level change accuracy **%.3f**; phantom "
                "reports %.1f%%; calibration error %.3f; Brier score %.3f.\n\n",
                episodes_, static_cast<long long>(rows_), static_cast<long long>(reported_), Accuracy(),
                100.0 * PhantomFraction(), CalibrationError(), BrierScore());
  out << line << "| state | true objects | recall | reported | precision |\n|---|---|---|---|---|\n";
  for (int s = 0; s < kNumObjectStates; ++s) {
    const ObjectState state = static_cast<ObjectState>(s);
    std::snprintf(line, sizeof(line), "| %s | %lld | %.3f | %lld | %.3f |\n", ObjectStateName(state),
                  static_cast<long long>(truth_total_[static_cast<size_t>(s)]), Recall(state),
                  static_cast<long long>(reported_total_[static_cast<size_t>(s)]), Precision(state));
    out << line;
  }
  out << "\n" << StateColumnsHeader("true state \\ reported", "not reported");
  for (int t = 0; t < kNumObjectStates; ++t) {
    const auto& counts = confusion_[static_cast<size_t>(t)];
    if (std::all_of(counts.begin(), counts.end(), [](int64_t c) { return c == 0; })) continue;
    out << "| " << ObjectStateName(static_cast<ObjectState>(t)) << " |";
    for (int s = 0; s <= kNumObjectStates; ++s) out << " " << confusion_[static_cast<size_t>(t)][static_cast<size_t>(s)] << " |";
    out << "\n";
  }
  out << "\n" << StateColumnsHeader("phantoms by cause \\ reported", "all");
  for (int c = 1; c < kNumPhantomCauses; ++c) {
    const PhantomCause cause = static_cast<PhantomCause>(c);
    out << "| " << PhantomCauseName(cause) << " |";
    int64_t all = 0;
    for (int s = 0; s < kNumObjectStates; ++s) {
      out << " " << Phantoms(cause, static_cast<ObjectState>(s)) << " |";
      all += Phantoms(cause, static_cast<ObjectState>(s));
    }
    out << " " << all << " |\n";
  }
  out << "\n| confidence | reported | right |\n|---|---|---|\n";
  for (size_t k = 0; k < bin_total_.size(); ++k) {
    if (bin_total_[k] == 0) continue;
    std::snprintf(line, sizeof(line), "| %.1f-%.1f | %lld | %.3f |\n", 0.1 * static_cast<double>(k),
                  0.1 * static_cast<double>(k + 1), static_cast<long long>(bin_total_[k]),
                  static_cast<double>(bin_right_[k]) / static_cast<double>(bin_total_[k]));
    out << line;
  }
  return out.str();
}

std::string ChangeScore::Json() const {
  auto number = [](double x) { return std::isnan(x) ? nlohmann::json(nullptr) : nlohmann::json(x); };
  nlohmann::json states = nlohmann::json::object();
  for (int s = 0; s < kNumObjectStates; ++s) {
    const ObjectState state = static_cast<ObjectState>(s);
    states[ObjectStateName(state)] = {{"true_objects", truth_total_[static_cast<size_t>(s)]},
                                      {"recall", number(Recall(state))},
                                      {"reported", reported_total_[static_cast<size_t>(s)]},
                                      {"precision", number(Precision(state))}};
  }
  nlohmann::json phantoms = nlohmann::json::object();
  for (int c = 1; c < kNumPhantomCauses; ++c) {
    nlohmann::json by_state = nlohmann::json::object();
    for (int s = 0; s < kNumObjectStates; ++s) {
      const ObjectState state = static_cast<ObjectState>(s);
      by_state[ObjectStateName(state)] = Phantoms(static_cast<PhantomCause>(c), state);
    }
    std::string key = PhantomCauseName(static_cast<PhantomCause>(c));
    std::replace(key.begin(), key.end(), ' ', '_');
    phantoms[key] = by_state;
  }
  nlohmann::json bins = nlohmann::json::array();
  for (size_t k = 0; k < bin_total_.size(); ++k) {
    bins.push_back({{"from", 0.1 * static_cast<double>(k)},
                    {"reported", bin_total_[k]},
                    {"right", bin_right_[k]},
                    {"mean_confidence", number(bin_total_[k] > 0 ? bin_confidence_[k] / static_cast<double>(bin_total_[k]) : kNaN)}});
  }
  return nlohmann::json{{"format", "smnet.change_score"},
                        {"episodes", episodes_},
                        {"objects", rows_},
                        {"reported", reported_},
                        {"accuracy", number(Accuracy())},
                        {"phantom_fraction", number(PhantomFraction())},
                        {"phantoms", phantoms},
                        {"calibration_error", number(CalibrationError())},
                        {"brier_score", number(BrierScore())},
                        {"states", states},
                        {"reliability", bins}}
      .dump(2);
}

}  // namespace smnet::match

#include "server/match/tools/report_truth.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include <Eigen/Core>

#include "common/box_iou.h"
#include "common/hungarian.h"

namespace smnet::match {

int ReportAgreement::num_agree() const {
  int agree = 0;
  for (const Row& row : rows) agree += row.agrees ? 1 : 0;
  return agree;
}

double ReportAgreement::Fraction() const {
  return rows.empty() ? 0.0 : static_cast<double>(num_agree()) / static_cast<double>(rows.size());
}

std::array<double, kNumObjectStates> ReportAgreement::FractionByState() const {
  std::array<int, kNumObjectStates> total{}, agree{};
  for (const Row& row : rows) {
    const size_t s = static_cast<size_t>(row.truth);
    ++total[s];
    agree[s] += row.agrees ? 1 : 0;
  }
  std::array<double, kNumObjectStates> fraction;
  for (size_t s = 0; s < fraction.size(); ++s) {
    fraction[s] = total[s] > 0 ? static_cast<double>(agree[s]) / total[s] : std::numeric_limits<double>::quiet_NaN();
  }
  return fraction;
}

std::string ReportAgreement::Table() const {
  std::ostringstream out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-5s %-16s %-10s | %-5s %-10s %5s\n", "truth", "label", "state", "uid",
                "reported", "IoU");
  out << line;
  for (const Row& row : rows) {
    if (row.found) {
      std::snprintf(line, sizeof(line), "%-5lld %-16s %-10s | %-5llu %-10s %5.2f %s\n",
                    static_cast<long long>(row.truth_uid), row.label.c_str(), ObjectStateName(row.truth),
                    static_cast<unsigned long long>(row.uid), ObjectStateName(row.reported), row.iou,
                    row.agrees ? "" : "<- differs");
    } else {
      std::snprintf(line, sizeof(line), "%-5lld %-16s %-10s | %-5s %-10s %5s <- not found\n",
                    static_cast<long long>(row.truth_uid), row.label.c_str(), ObjectStateName(row.truth), "-",
                    "-", "-");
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
  out << "; " << unpaired_report_objects << " reported objects match no true object\n";
  return out.str();
}

ReportAgreement CompareReportWithTruth(const proto::ChangeReport& report, const sim::Episode& episode,
                                       double min_iou) {
  ReportAgreement agreement;
  std::vector<Box3> places;
  for (const sim::ObjectTruth& truth : episode.objects) {
    if (!(truth.observed_a || truth.observed_b)) continue;
    ReportAgreement::Row row;
    row.truth_uid = truth.uid;
    row.label = truth.label;
    row.truth = truth.state;
    agreement.rows.push_back(row);
    places.push_back(truth.in_b ? truth.box_b : episode.b_from_a.Apply(truth.box_a));
  }
  const size_t n = places.size(), m = report.objects.size();
  Eigen::MatrixXd cost = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < m; ++j) {
      const proto::ObjectChange& o = report.objects[j];
      cost(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = -BoxIoU3D(o.has_after ? o.after : o.before, places[i]);
    }
  }
  const std::vector<int> assignment = SolveAssignment(cost);
  std::vector<char> paired(m, 0);
  for (size_t i = 0; i < n; ++i) {
    const int j = assignment[i];
    if (j < 0) continue;
    const double iou = -cost(static_cast<Eigen::Index>(i), j);
    if (iou < min_iou) continue;
    ReportAgreement::Row& row = agreement.rows[i];
    const proto::ObjectChange& o = report.objects[static_cast<size_t>(j)];
    row.found = true;
    row.uid = o.uid;
    row.reported = o.state;
    row.iou = iou;
    row.agrees = o.state == row.truth;
    paired[static_cast<size_t>(j)] = 1;
  }
  for (char p : paired) agreement.unpaired_report_objects += p ? 0 : 1;
  return agreement;
}

}  // namespace smnet::match

#include "server/match/hungarian_matchers.h"

#include <cmath>
#include <limits>
#include <utility>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/file_io.h"
#include "common/hungarian.h"
#include "common/json_reader.h"
#include "common/options.h"

namespace smnet::match {
namespace {

using nlohmann::json;

constexpr const char* kSchema = "smnet.mahalanobis";
constexpr int kVersion = 1;

std::string Index(const std::string& path, size_t i) { return path + "[" + std::to_string(i) + "]"; }

// The descriptor matrices of `a` and `b`, all rows of length `dim`, or of the first object's length when
// `dim` is 0.
void DescriptorPair(const std::vector<Detection>& a, const std::vector<Detection>& b, int dim, const std::string& what,
                    Eigen::MatrixXd* fa, Eigen::MatrixXd* fb) {
  *fa = DescriptorMatrix(a, dim, what, "A");
  if (dim == 0 && !a.empty()) dim = static_cast<int>(fa->cols());
  *fb = DescriptorMatrix(b, dim, what, "B");
  if (dim == 0 && !b.empty()) dim = static_cast<int>(fb->cols());
  // With one map empty its matrix still needs the other's width for the products below.
  if (a.empty()) fa->resize(0, dim);
  if (b.empty()) fb->resize(0, dim);
}

}  // namespace

Eigen::MatrixXd DescriptorMatrix(const std::vector<Detection>& objects, int dim, const std::string& what,
                                 const std::string& map) {
  if (objects.empty()) return Eigen::MatrixXd(0, dim);
  if (dim == 0) dim = static_cast<int>(objects[0].descriptor.size());
  Eigen::MatrixXd matrix(static_cast<Eigen::Index>(objects.size()), dim);
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::vector<float>& descriptor = objects[i].descriptor;
    const std::string where = what + ": " + map + " object " + std::to_string(i) + ": ";
    if (descriptor.empty()) throw InputError(where + "has no descriptor");
    if (static_cast<int>(descriptor.size()) != dim) {
      throw InputError(where + "descriptor has " + std::to_string(descriptor.size()) + " values, expected " +
                       std::to_string(dim));
    }
    for (int k = 0; k < dim; ++k) {
      if (!std::isfinite(descriptor[k])) {
        throw InputError(where + "descriptor[" + std::to_string(k) + "] is not finite");
      }
      matrix(static_cast<Eigen::Index>(i), k) = descriptor[k];
    }
  }
  return matrix;
}

Eigen::MatrixXd PairwiseDistances(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  SMNET_CHECK(a.cols() == b.cols());
  Eigen::MatrixXd distances(a.rows(), b.rows());
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index j = 0; j < b.rows(); ++j) distances(i, j) = (a.row(i) - b.row(j)).norm();
  }
  return distances;
}

MatchResult AssignByDistance(const Eigen::MatrixXd& distances) {
  const std::vector<int> column_of_row = SolveAssignment(distances);
  std::vector<std::pair<int, int>> pairs;
  for (size_t i = 0; i < column_of_row.size(); ++i) {
    if (column_of_row[i] >= 0) pairs.emplace_back(static_cast<int>(i), column_of_row[i]);
  }
  return MakeMatchResult(-distances, std::move(pairs));
}

MatchResult HungarianL2Matcher::Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const {
  Eigen::MatrixXd fa, fb;
  DescriptorPair(a, b, 0, "HungarianL2Matcher", &fa, &fb);
  return AssignByDistance(PairwiseDistances(fa, fb));
}

MatchResult HungarianMahalanobisMatcher::Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const {
  Eigen::MatrixXd fa, fb;
  DescriptorPair(a, b, metric_.dim(), "HungarianMahalanobisMatcher", &fa, &fb);
  return AssignByDistance(PairwiseDistances(metric_.Whiten(fa), metric_.Whiten(fb)));
}

void MahalanobisOptions::Check() const {
  if (!(shrinkage > 0.0 && shrinkage <= 1.0)) {
    throw OptionsError("MahalanobisOptions.shrinkage = " + std::to_string(shrinkage) + ": must be in (0, 1]");
  }
}

MahalanobisMetric::MahalanobisMetric(Eigen::VectorXd mean, Eigen::MatrixXd covariance, int num_samples,
                                     double shrinkage, const std::string& source)
    : mean_(std::move(mean)),
      covariance_(std::move(covariance)),
      cholesky_(covariance_),
      num_samples_(num_samples),
      shrinkage_(shrinkage) {
  if (cholesky_.info() != Eigen::Success) throw InputError(source + ": not positive definite");
}

MahalanobisMetric MahalanobisMetric::Fit(const std::vector<std::vector<float>>& descriptors,
                                         const MahalanobisOptions& options) {
  options.Check();
  const std::string what = "MahalanobisMetric::Fit";
  if (descriptors.size() < 2) {
    throw InputError(what + ": needs at least 2 descriptors, got " + std::to_string(descriptors.size()));
  }
  std::vector<Detection> objects(descriptors.size());
  for (size_t i = 0; i < descriptors.size(); ++i) objects[i].descriptor = descriptors[i];
  const Eigen::MatrixXd x = DescriptorMatrix(objects, 0, what, "training");
  const Eigen::Index n = x.rows(), d = x.cols();
  Eigen::VectorXd mean = x.colwise().mean().transpose();
  const Eigen::MatrixXd centred = x.rowwise() - mean.transpose();
  const Eigen::MatrixXd sample = centred.transpose() * centred / static_cast<double>(n - 1);
  const double average_variance = sample.trace() / static_cast<double>(d);
  if (!(average_variance > 0.0)) throw InputError(what + ": the descriptors have no variance (all equal)");
  const double lambda = options.shrinkage;
  Eigen::MatrixXd covariance = (1.0 - lambda) * sample;
  covariance.diagonal().array() += lambda * average_variance;
  return MahalanobisMetric(std::move(mean), std::move(covariance), static_cast<int>(n), lambda, what + ": covariance");
}

Eigen::MatrixXd MahalanobisMetric::Whiten(const Eigen::MatrixXd& descriptors) const {
  SMNET_CHECK(descriptors.cols() == dim());
  // Rows x^T become (L^-1 x)^T = x^T L^-T.
  return cholesky_.matrixL().solve(descriptors.transpose()).transpose();
}

double MahalanobisMetric::Distance(const Eigen::VectorXd& x, const Eigen::VectorXd& y) const {
  SMNET_CHECK(x.size() == dim() && y.size() == dim());
  return cholesky_.matrixL().solve(x - y).norm();
}

std::string MahalanobisMetric::ToJson(int indent) const {
  json covariance = json::array();
  for (Eigen::Index r = 0; r < covariance_.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < covariance_.cols(); ++c) row.push_back(covariance_(r, c));
    covariance.push_back(std::move(row));
  }
  const json doc{{"schema", kSchema},
                 {"version", kVersion},
                 {"dim", dim()},
                 {"num_samples", num_samples_},
                 {"shrinkage", shrinkage_},
                 {"mean", std::vector<double>(mean_.data(), mean_.data() + mean_.size())},
                 {"covariance", std::move(covariance)}};
  return doc.dump(indent);
}

MahalanobisMetric MahalanobisMetric::FromJson(const std::string& text, const std::string& source) {
  const JsonReader reader(source);
  const json doc = reader.Parse(text);
  reader.CheckSchema(doc, kSchema, kVersion);
  const int64_t dim = reader.Integer(reader.Field(doc, "$", "dim"), "$.dim");
  if (dim <= 0) reader.Fail("$.dim", "must be > 0");
  const int64_t num_samples = reader.Integer(reader.Field(doc, "$", "num_samples"), "$.num_samples");
  if (num_samples < 2 || num_samples > std::numeric_limits<int>::max()) {
    reader.Fail("$.num_samples", "must be an integer >= 2");
  }
  const double shrinkage = reader.Number(reader.Field(doc, "$", "shrinkage"), "$.shrinkage");
  if (!(shrinkage > 0.0 && shrinkage <= 1.0)) reader.Fail("$.shrinkage", "must be in (0, 1]");
  const size_t size = static_cast<size_t>(dim);
  const json& mean_json = reader.Array(reader.Field(doc, "$", "mean"), "$.mean", size);
  Eigen::VectorXd mean(dim);
  for (size_t k = 0; k < size; ++k) mean[k] = reader.Number(mean_json[k], Index("$.mean", k));
  const json& rows = reader.Array(reader.Field(doc, "$", "covariance"), "$.covariance", size);
  Eigen::MatrixXd covariance(dim, dim);
  for (size_t r = 0; r < size; ++r) {
    const std::string row_path = Index("$.covariance", r);
    const json& row = reader.Array(rows[r], row_path, size);
    for (size_t c = 0; c < size; ++c) covariance(r, c) = reader.Number(row[c], Index(row_path, c));
  }
  for (size_t r = 0; r < size; ++r) {
    for (size_t c = 0; c < r; ++c) {
      if (covariance(r, c) != covariance(c, r)) {
        reader.Fail(Index(Index("$.covariance", r), c), "differs from $.covariance[" + std::to_string(c) + "][" +
                                                            std::to_string(r) + "] (must be symmetric)");
      }
    }
  }
  return MahalanobisMetric(std::move(mean), std::move(covariance), static_cast<int>(num_samples), shrinkage,
                           source + ": $.covariance");
}

void MahalanobisMetric::Write(const std::string& path) const { WriteFileAtomically(path, ToJson()); }

MahalanobisMetric MahalanobisMetric::Read(const std::string& path) { return FromJson(ReadFileToString(path), path); }

}  // namespace smnet::match

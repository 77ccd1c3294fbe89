#include "server/match/optimal_transport.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"

namespace smnet::match {
namespace {

// Scalings beyond these bounds are folded into the log-potentials before they overflow double precision.
constexpr double kAbsorbAbove = 1e50;
constexpr double kAbsorbBelow = 1e-50;

bool NeedsAbsorbing(const Eigen::VectorXd& scaling) {
  for (Eigen::Index k = 0; k < scaling.size(); ++k) {
    const double s = scaling(k);
    if (s > kAbsorbAbove || (s > 0.0 && s < kAbsorbBelow)) return true;
  }
  return false;
}

// Moves the positive scalings into the log-potentials; zero scalings (objects of zero mass) stay zero.
void Absorb(Eigen::VectorXd* scaling, Eigen::VectorXd* potential) {
  for (Eigen::Index k = 0; k < scaling->size(); ++k) {
    if ((*scaling)(k) > 0.0) {
      (*potential)(k) += std::log((*scaling)(k));
      (*scaling)(k) = 1.0;
    }
  }
}

// Below this, a kernel row's (column's) weighted sum has lost its precision to underflow.
constexpr double kUnderflow = 1e-200;

// log sum_k exp(x_k + log w_k) over the entries of positive weight w; -infinity if none.
double LogSumExp(const Eigen::VectorXd& x, const Eigen::VectorXd& w) {
  double top = -INFINITY;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    if (w(k) > 0.0) top = std::max(top, x(k) + std::log(w(k)));
  }
  if (top == -INFINITY) return top;
  double sum = 0.0;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    if (w(k) > 0.0) sum += std::exp(x(k) + std::log(w(k)) - top);
  }
  return top + std::log(sum);
}

}  // namespace

Eigen::MatrixXd SinkhornLogAssignment(const Eigen::MatrixXd& scores, const Eigen::VectorXd& dustbin_a,
                                      const Eigen::VectorXd& dustbin_b, double corner, int iterations) {
  const Eigen::Index m = scores.rows(), n = scores.cols();
  if (dustbin_a.size() != m || dustbin_b.size() != n) {
    throw InputError("sinkhorn: dustbins of " + std::to_string(dustbin_a.size()) + " and " +
                     std::to_string(dustbin_b.size()) + " scores for a " + std::to_string(m) + " x " +
                     std::to_string(n) + " score matrix");
  }
  if (!scores.allFinite() || !dustbin_a.allFinite() || !dustbin_b.allFinite() || !std::isfinite(corner)) {
    throw InputError("sinkhorn: scores must be finite");
  }
  if (iterations < 1) throw InputError("sinkhorn: iterations must be at least 1");
  if (m + n == 0) return Eigen::MatrixXd::Zero(1, 1);

  Eigen::MatrixXd couplings(m + 1, n + 1);
  couplings.topLeftCorner(m, n) = scores;
  couplings.col(n).head(m) = dustbin_a;
  couplings.row(m).head(n) = dustbin_b.transpose();
  couplings(m, n) = corner;
  // Marginals of one unit of total mass: objects 1 / (m + n) each, each dustbin the other map's share.
  const double total = static_cast<double>(m + n);
  Eigen::VectorXd mu = Eigen::VectorXd::Constant(m + 1, 1.0 / total);
  Eigen::VectorXd nu = Eigen::VectorXd::Constant(n + 1, 1.0 / total);
  mu(m) = static_cast<double>(n) / total;
  nu(n) = static_cast<double>(m) / total;

  // The plan is exp(couplings + f + g) scaled by a and b; f starts at minus each row's maximum so that the
  // kernel cannot overflow, and the scalings are folded into f and g whenever they grow extreme.
  Eigen::VectorXd f = -couplings.rowwise().maxCoeff();
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n + 1);
  auto kernel_of = [&] { return ((couplings.colwise() + f).rowwise() + g.transpose()).array().exp().matrix().eval(); };
  Eigen::MatrixXd kernel = kernel_of();
  Eigen::VectorXd a = Eigen::VectorXd::Ones(m + 1), b = Eigen::VectorXd::Ones(n + 1);
  // One half-iteration: the scalings that give each row (column) its mass. A row whose kernel underflowed is
  // updated in the log domain instead, its scaling folded into its potential and its kernel row recomputed.
  auto scale_rows = [&] {
    const Eigen::VectorXd sums = kernel * b;
    for (Eigen::Index i = 0; i <= m; ++i) {
      if (mu(i) == 0.0) {
        a(i) = 0.0;
      } else if (sums(i) > kUnderflow) {
        a(i) = mu(i) / sums(i);
      } else {
        f(i) = std::log(mu(i)) - LogSumExp(couplings.row(i).transpose() + g, b);
        a(i) = 1.0;
        kernel.row(i) = ((couplings.row(i) + g.transpose()).array() + f(i)).exp().matrix();
      }
    }
  };
  auto scale_cols = [&] {
    const Eigen::VectorXd sums = kernel.transpose() * a;
    for (Eigen::Index j = 0; j <= n; ++j) {
      if (nu(j) == 0.0) {
        b(j) = 0.0;
      } else if (sums(j) > kUnderflow) {
        b(j) = nu(j) / sums(j);
      } else {
        g(j) = std::log(nu(j)) - LogSumExp(couplings.col(j) + f, a);
        b(j) = 1.0;
        kernel.col(j) = ((couplings.col(j) + f).array() + g(j)).exp().matrix();
      }
    }
  };
  for (int it = 0; it < iterations; ++it) {
    scale_rows();
    scale_cols();
    if (NeedsAbsorbing(a) || NeedsAbsorbing(b)) {
      Absorb(&a, &f);
      Absorb(&b, &g);
      kernel = kernel_of();
    }
  }
  // log P = couplings + log-potentials + log-scalings, times m + n so that each object's row or column sums to 1.
  const Eigen::VectorXd u = f + a.array().log().matrix(), v = g + b.array().log().matrix();
  return (((couplings.colwise() + u).rowwise() + v.transpose()).array() + std::log(total)).matrix();
}

std::vector<std::pair<int, int>> DecodeMutualBest(const Eigen::MatrixXd& log_p, double threshold) {
  const Eigen::Index m = log_p.rows() - 1, n = log_p.cols() - 1;
  std::vector<std::pair<int, int>> pairs;
  if (m <= 0 || n <= 0) return pairs;
  // Best column of each row and best row of each column, the dustbins included, so that an object whose
  // dustbin is more probable than any match is left unmatched.
  std::vector<Eigen::Index> best_row(static_cast<size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) log_p.col(j).maxCoeff(&best_row[static_cast<size_t>(j)]);
  for (Eigen::Index i = 0; i < m; ++i) {
    Eigen::Index j = 0;
    log_p.row(i).maxCoeff(&j);
    if (j < n && best_row[static_cast<size_t>(j)] == i && std::exp(log_p(i, j)) > threshold) {
      pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  }
  return pairs;
}

}  // namespace smnet::match

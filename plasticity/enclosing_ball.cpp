#include "plasticity/enclosing_ball.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <list>
#include <numeric>
#include <random>
#include <vector>

#include "common/error.hpp"

namespace shakedown::plasticity {

namespace {

// ---------------------------------------------------------------------------------------
// Welzl / Gärtner move-to-front. One ball is kept for all recursion levels: after a
// recursive call returns, the ball it left is the correct ball of the current level (the
// smallest ball through the support and the points scanned so far), as in Gärtner's
// Miniball. std::list keeps the outer levels' end iterators valid while points move.
class MebSolver {
 public:
  explicit MebSolver(const Eigen::MatrixXd& points)
      : points_(points), dim_(static_cast<int>(points.rows())) {
    // Welzl's expected O(N) needs the points in random order: sampled paths arrive sorted
    // along the curve, which makes the recursion quadratic. A fixed seed keeps it
    // deterministic.
    std::vector<int> order(static_cast<std::size_t>(points.cols()));
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(20261214u));
    order_.assign(order.begin(), order.end());
    const Eigen::VectorXd extent = points.rowwise().maxCoeff() - points.rowwise().minCoeff();
    // Points within this squared distance of the boundary count as inside: rounding in the
    // circumcentre solve must not send the recursion after points already on the sphere.
    slack_ = 1e-13 * std::max(extent.squaredNorm(), std::numeric_limits<double>::min());
    centre_ = Eigen::VectorXd::Zero(dim_);
  }

  Ball solve() {
    move_to_front(order_.end());
    Ball b;
    b.centre = centre_;
    b.radius = std::sqrt(std::max(radius2_, 0.0));
    b.support = support_size_;
    return b;
  }

 private:
  void ball_through_support() {
    const std::size_t m = support_.size();
    support_size_ = static_cast<int>(m);
    if (m == 0) {
      radius2_ = -1.0;  // the empty ball: every point is outside
      return;
    }
    const Eigen::VectorXd p0 = points_.col(support_[0]);
    if (m == 1) {
      centre_ = p0;
      radius2_ = 0.0;
      return;
    }
    // Centre c = p0 + A λ in the affine hull of the support, equidistant from all of it:
    // 2 (p_i − p0)·(c − p0) = |p_i − p0|²  ⇔  (AᵀA) λ = diag(AᵀA) / 2.
    Eigen::MatrixXd a(dim_, static_cast<Eigen::Index>(m - 1));
    for (std::size_t i = 1; i < m; ++i)
      a.col(static_cast<Eigen::Index>(i - 1)) = points_.col(support_[i]) - p0;
    const Eigen::MatrixXd gram = a.transpose() * a;
    const Eigen::VectorXd rhs = 0.5 * gram.diagonal();
    // Complete orthogonal decomposition: a support that is affinely dependent up to rounding
    // still gives the minimum-norm (smallest) solution instead of a blow-up.
    const Eigen::VectorXd lambda = gram.completeOrthogonalDecomposition().solve(rhs);
    centre_ = p0 + a * lambda;
    radius2_ = 0.0;
    for (int s : support_) radius2_ = std::max(radius2_, (points_.col(s) - centre_).squaredNorm());
  }

  [[nodiscard]] bool outside(int i) const {
    if (radius2_ < 0.0) return true;
    return (points_.col(i) - centre_).squaredNorm() > radius2_ + slack_;
  }

  void move_to_front(std::list<int>::iterator end) {
    ball_through_support();
    if (static_cast<int>(support_.size()) == dim_ + 1) return;
    for (auto it = order_.begin(); it != end;) {
      auto next = std::next(it);
      if (outside(*it)) {
        support_.push_back(*it);
        move_to_front(it);
        support_.pop_back();
        order_.splice(order_.begin(), order_, it);
      }
      it = next;
    }
  }

  const Eigen::MatrixXd& points_;
  int dim_;
  std::list<int> order_;
  std::vector<int> support_;
  Eigen::VectorXd centre_;
  double radius2_ = -1.0;
  double slack_ = 0.0;
  int support_size_ = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------

Ball minimum_enclosing_ball(const Eigen::MatrixXd& points) {
  if (points.rows() < 1 || points.cols() < 1)
    throw Error(fmt::format(
        "minimum_enclosing_ball: points must be a d x N matrix with d >= 1 and N >= 1 (got {} x "
        "{})",
        points.rows(), points.cols()));
  if (!points.allFinite())
    throw Error("minimum_enclosing_ball: every coordinate of the points must be finite");
  return MebSolver(points).solve();
}

}  // namespace shakedown::plasticity

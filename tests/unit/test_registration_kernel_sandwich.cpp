// SPDX-License-Identifier: BSD-3-Clause
// The honest covariance's kernel sandwich (spherecal/registration/detail/kernel_sandwich.h)
// against the dense products it replaces, bit for bit: random blocks and kernels of 1 to 72
// samples (every remainder of 3m by 8, one and two row blocks of Eigen's kernel), including the
// rows and columns where that kernel orders the sum differently; and the residual-maker
// sandwich Q X Q against the dense products, to rounding.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <string>

#include "spherecal/registration/detail/kernel_sandwich.h"

namespace {

Eigen::MatrixXd kernelSandwichDense(const spherecal::AlignedVector<Eigen::Matrix3d>& D, const Eigen::MatrixXd& k) {
  const Eigen::Index m = k.rows(), n = 3 * m;
  Eigen::MatrixXd Dm = Eigen::MatrixXd::Zero(n, n), K = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < m; ++i) {
    Dm.block<3, 3>(3 * i, 3 * i) = D[static_cast<std::size_t>(i)];
    for (Eigen::Index j = 0; j < m; ++j) K.block<3, 3>(3 * i, 3 * j) = k(i, j) * Eigen::Matrix3d::Identity();
  }
  return Dm * K * Dm.transpose();
}

TEST(KernelSandwich, EqualsTheDenseProductsBitForBit) {
  for (unsigned seed = 1; seed <= 2; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    for (int m = 1; m <= 72; ++m) {
      SCOPED_TRACE("seed " + std::to_string(seed) + ", m " + std::to_string(m));
      spherecal::AlignedVector<Eigen::Matrix3d> D(static_cast<std::size_t>(m));
      for (Eigen::Matrix3d& b : D)
        for (int e = 0; e < 9; ++e) b(e) = normal(rng) * std::exp(3 * normal(rng));  // magnitudes over decades
      D[0](0, 1) = 0;  // a whitening factor's triangle of exact zeros
      Eigen::MatrixXd k(m, m);
      for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j) k(i, j) = 1.5 + normal(rng);
      const Eigen::MatrixXd fast = spherecal::detail::kernelSandwich(D, k), dense = kernelSandwichDense(D, k);
      ASSERT_EQ(fast.rows(), 3 * m);
      ASSERT_EQ(fast.cols(), 3 * m);
      int differ = 0;
      for (Eigen::Index e = 0; e < dense.size(); ++e) differ += !(fast(e) == dense(e));
      EXPECT_EQ(differ, 0);
    }
  }
}

// Q X Q by the low-rank form against (Q * X) * Q with Q = I - J (J^T J)^-1 J^T formed
// densely: k = 6, 9, 10, 11 unknowns (the models' sizes), 3 to 100 samples, X symmetric with
// a large part Q removes (a constant and a linear pattern, as the robot kernel's are) beside
// a small one it keeps. Rounding bound: a few hundred ulps of X's largest entry.
TEST(ResidualSandwich, EqualsTheDenseProductsToRounding) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  for (int k : {6, 9, 10, 11})
    for (int m : {4, 5, 10, 30, 100}) {
      const Eigen::Index n = 3 * m;
      if (n <= k) continue;
      SCOPED_TRACE("k " + std::to_string(k) + ", m " + std::to_string(m));
      Eigen::MatrixXd J(n, k);
      for (Eigen::Index e = 0; e < J.size(); ++e) J(e) = normal(rng) * (e % 3 == 0 ? 100.0 : 1.0);
      const Eigen::MatrixXd Hinv = (J.transpose() * J).ldlt().solve(Eigen::MatrixXd::Identity(k, k));
      const Eigen::MatrixXd JH = J * Hinv;
      Eigen::MatrixXd A(n, 3);
      for (Eigen::Index e = 0; e < A.size(); ++e) A(e) = normal(rng);
      const Eigen::MatrixXd big = J.leftCols(2) * J.leftCols(2).transpose();  // absorbed by Q
      const Eigen::MatrixXd X = 1e3 * big + A * A.transpose();
      const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(n, n) - JH * J.transpose();
      const Eigen::MatrixXd dense = Q * X * Q;
      const Eigen::MatrixXd fast = spherecal::detail::residualSandwich(X, J, JH);
      ASSERT_EQ(fast.rows(), n);
      ASSERT_EQ(fast.cols(), n);
      const double scale = X.cwiseAbs().maxCoeff();
      EXPECT_LE((fast - dense).cwiseAbs().maxCoeff(), 1e-13 * scale);
      // Q r = r for a residual vector: the sandwich's kept part is what Q keeps.
      EXPECT_LE((Q * fast - fast).cwiseAbs().maxCoeff(), 1e-13 * scale);
    }
}

}  // namespace

// SPDX-License-Identifier: BSD-3-Clause
// The circle fit's iterations (Liu 2021 eq. 6-8): the fit state with its sigma policy
// (Fitter), the algebraic IRLS, the geometric IRLS / Newton loop, and the result's counts,
// sigma and covariance from the last pass. circle_fit.cpp checks the input and chooses the
// start (warm or cold); circle_passes.cpp holds the vectorized passes.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>

#include "circle_fit_internal.h"
#include "spherecal/error.h"
#include "spherecal/geometry/circle_fit.h"

namespace spherecal {

using circle_detail::Sums;
using circle_detail::absResidualsFloatOf;
using circle_detail::absToFloatOf;
using circle_detail::accumulateAny;
using circle_detail::algebraicFit;
using circle_detail::medianOfAbs;
using circle_detail::relChange;
using circle_detail::residualsOf;
using circle_detail::solveStep;
using circle_detail::toMatrix;
using circle_detail::tukeyWeightsOf;

namespace {

/// Per-thread scratch: no allocation per call once warm (fits run on many threads in batch).
struct Scratch {
  std::vector<double> d, w, rho;
  std::vector<float> a;
};
/// At least n entries; grows only, so alternating sizes (warm subset, all points) do not
/// refill the buffer on every call.
template <typename T>
void grow(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
}
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

/// Sigma (eq. 8) is re-estimated in the first kSigmaUpdates iterations, then frozen and
/// checked at convergence (Fitter::sigmaIsConsistent).
constexpr int kSigmaUpdates = 3;
/// Sigma's self-consistency at convergence, relative to the tolerance's own scale: tau
/// then changes the estimate by about kConsistency * tolerance * r * (the estimate's
/// standard error in units of sigma / sqrt(n), ~1-3 on arcs). 1.0 let two runs on the same
/// points in another order (other warm-start subsets) differ by ~3 tolerance * r; 0.1
/// keeps them within one tolerance for ~0.3 more passes and 0.6 more medians per fit
/// (measured over 200 arcs of 800 points, 5 % spikes).
constexpr double kConsistency = 0.1;
/// The fit state: circle, tau policy, and the result's fields.
class Fitter {
 public:
  Fitter(const Eigen::Vector2d* p, std::size_t n, const CircleFitOptions& o)
      : p_(p), n_(n), o_(o), s_(scratch()) {
    grow(s_.d, n);
  }

  /// Liu 2021 eq. (8) at c, floored; sets tau.
  void estimateSigma(const Circle& c) {
    if (o_.geometric && o_.weight == TukeyWeight::Biweight) {
      // The vector pass recomputes d from rho, so d need not be kept.
      grow(s_.a, n_);
      grow(s_.rho, n_);
      absResidualsFloatOf(p_->data(), n_, c, s_.a.data(), s_.rho.data());
      rho_at_ = c;
      rho_valid_ = true;
      absd_valid_ = false;
      sigma_ = medianOfAbs(s_.a.data(), n_, 0.6745 * sigma_, guessSpread());
      tau_ = o_.tuning * std::max(sigma_, o_.sigma_floor * std::abs(c.r));
      d_fresh_ = false;
      moved_ = 0;
      ++sigma_updates_;
      return;
    }
    residualsOf(p_->data(), n_, c, s_.d.data());
    grow(s_.a, n_);
    absToFloatOf(s_.d.data(), n_, s_.a.data());
    absd_valid_ = false;
    sigma_ = medianOfAbs(s_.a.data(), n_, 0.6745 * sigma_, guessSpread());
    tau_ = o_.tuning * std::max(sigma_, o_.sigma_floor * std::abs(c.r));
    d_fresh_ = true;
    moved_ = 0;
    ++sigma_updates_;
  }

  /// How far the last sigma may be from the next median, as a factor (it only narrows the
  /// selection; a miss falls back to selecting over all values): in the first iterations
  /// (or from the warm subset's 100 points, ~10 % standard error) sigma moves by tens of
  /// percent; once frozen, a new estimate is a consistency check that passes only within
  /// 0.1 % - 3 % (kConsistency), so 5 % nearly always holds and leaves ~1/4 of the
  /// candidates (measured: 34 instead of ~130 of 800 with 5 % spikes).
  double guessSpread() const { return sigma_updates_ >= kSigmaUpdates ? 1.05 : 1.2; }

  /// The pass at c: with rho from the residual pass at the same circle when there was one
  /// (no second sqrt), and for the robust full pass |d| kept for sigmaIsConsistent.
  Sums pass(bool full, const Circle& c, const double* d_known, double* w_out) {
    const bool same = rho_valid_ && c.x == rho_at_.x && c.z == rho_at_.z && c.r == rho_at_.r;
    const bool keep = o_.robust && full && o_.geometric && o_.weight == TukeyWeight::Biweight;
    if (keep) grow(s_.a, n_);
    Sums s = accumulateAny(o_.robust, full, p_, n_, c, o_.weight, tau_, d_known, w_out,
                           same ? s_.rho.data() : nullptr, keep ? s_.a.data() : nullptr);
    absd_valid_ = keep;
    if (keep) absd_at_ = c;
    return s;
  }

  /// Sigma (hence tau) is re-estimated in the first kSigmaUpdates iterations, then frozen.
  /// The fixed point stays the self-consistent one of eq. (6)-(8): at convergence, if the
  /// circle moved enough since the last estimate to change the median by more than
  /// eps = kConsistency tolerance r / (sigma / sqrt(n)) relative (the estimate moves by
  /// about eps times its standard error when tau changes by eps relative), sigma is
  /// re-estimated and the iteration continues. |d_i| moves by at most |dc| + |dr|, and so
  /// does their median.
  bool sigmaIsConsistent(const Circle& c) {
    // Floored at 1e-6: the median is taken in float (rounding ~6e-8 relative).
    const double eps = std::max(1e-6, kConsistency * o_.tolerance * std::abs(c.r) *
                                          std::sqrt(double(n_)) / std::max(sigma_, 1e-300));
    if (moved_ / 0.6745 <= eps * sigma_) return true;
    if (absd_valid_) {
      // The last full pass left |d| at its circle: sigma there, and |d_i| at c differ
      // from those by at most the move since, which bounds the median's change too.
      const double there = medianOfAbs(s_.a.data(), n_, 0.6745 * sigma_, guessSpread());
      const double gap = std::hypot(c.x - absd_at_.x, c.z - absd_at_.z) + std::abs(c.r - absd_at_.r);
      if (std::abs(there - sigma_) + gap / 0.6745 <= eps * sigma_) return true;
    }
    const double old = sigma_, old_tau = tau_;
    estimateSigma(c);
    if (!(std::abs(sigma_ - old) <= eps * std::max(old, 1e-300))) return false;
    // Consistent: keep the sigma the last iteration used, so that its pass (weights,
    // covariance) describes the reported fit and need not be repeated.
    sigma_ = old;
    tau_ = old_tau;
    return true;
  }

  void noteMove(const Circle& a, const Circle& b) {
    moved_ += std::hypot(a.x - b.x, a.z - b.z) + std::abs(a.r - b.r);
  }

  const Eigen::Vector2d* p_;
  std::size_t n_;
  const CircleFitOptions& o_;
  Scratch& s_;
  double sigma_ = 0, tau_ = 0, moved_ = 0;
  Circle rho_at_, absd_at_;  // where s_.rho and the |d| in s_.a were taken
  bool rho_valid_ = false, absd_valid_ = false;
  bool d_fresh_ = false;
  int sigma_updates_ = 0;
};



/// Liu 2021 eq. (6)-(8): reweighted algebraic fits from `c` (robust, not geometric). Returns
/// the iterations run; `converged` when the change fell below the tolerance with sigma
/// consistent.
int algebraicIrls(Fitter& f, const Eigen::Vector2d* p, std::size_t n, Circle& c, const CircleFitOptions& o,
                  bool& converged) {
  Scratch& ws = f.s_;
  int iterations = 0;
  ws.w.resize(n);
  for (; iterations < o.max_iterations; ++iterations) {
    if (iterations < kSigmaUpdates) {
      f.estimateSigma(c);
    } else {
      residualsOf(p->data(), n, c, ws.d.data());
    }
    if (tukeyWeightsOf(o.weight, ws.d.data(), n, f.tau_, ws.w.data()) < 3) break;
    Circle next;
    try {
      next = algebraicFit(p, n, o.start, ws.w.data());
    } catch (const DegenerateData&) {
      break;  // the weighted core became degenerate: keep the last good circle
    }
    const double change = relChange(next, c);
    f.noteMove(next, c);
    c = next;
    if (change < o.tolerance && f.sigmaIsConsistent(c)) {
      converged = true;
      ++iterations;
      break;
    }
  }
  return iterations;
}

/// The result's counts, RMS, sigma and covariance from the pass `s` at the final circle:
/// unweighted sigma^2 (J^T J)^-1, Tukey-weighted the M-estimator sandwich (fitCircle's doc).
void fillFromPass(CircleFit& out, const Sums& s, double sigma, bool robust, std::size_t n) {
  // The pass counts the points with weight > 0 (a point at the centre has weight 0).
  out.inliers = robust ? s.inliers : n;
  const double m = static_cast<double>(out.inliers);
  out.rms = s.inliers > 0 ? std::sqrt(s.ss / double(s.inliers)) : 0.0;
  const double dof = m > 3 ? m / (m - 3) : 1.0;
  if (!robust) {
    std::fill(out.weights.begin(), out.weights.end(), 1.0);
    out.sigma = m > 3 ? std::sqrt(s.ss / (m - 3)) : 0.0;
    Eigen::LDLT<Eigen::Matrix3d> ldlt(toMatrix(s.H));
    if (ldlt.info() == Eigen::Success && ldlt.isPositive())
      out.covariance = out.sigma * out.sigma * ldlt.solve(Eigen::Matrix3d::Identity());
  } else {
    out.sigma = sigma;
    Eigen::LLT<Eigen::Matrix3d> llt(toMatrix(s.A));
    Eigen::Matrix3d cov = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
    if (llt.info() == Eigen::Success) {
      const Eigen::Matrix3d Ai = llt.solve(Eigen::Matrix3d::Identity());
      cov = dof * Ai * toMatrix(s.B) * Ai;
    }
    if (!cov.allFinite()) {
      // Too few points in the Tukey core for the sandwich: sigma^2 (J^T W J)^-1.
      Eigen::LDLT<Eigen::Matrix3d> ldlt(toMatrix(s.H));
      cov = sigma * sigma * ldlt.solve(Eigen::Matrix3d::Identity());
    }
    if (cov.allFinite()) out.covariance = 0.5 * (cov + cov.transpose());
  }
}

/// What the iterations leave for the result: their count, whether they converged, and the
/// pass at the final circle when the last iteration made a full one at the reported tau.
/// The result's fields come from that pass, or from one at the final circle: the last step
/// was below the tolerance, so its effect on weights, RMS and covariance is of that order.
struct FitProgress {
  int iterations = 0;
  bool converged = false;
  Sums last;
  bool have_last = false;
};

/// Geometric IRLS: each iteration is one pass (residuals, weights, normal equations)
/// and a 3x3 solve. Once sigma is frozen the step is Newton's on sum rho(d) (A =
/// sum psi' J J^T: quadratic convergence near the optimum) when A is positive definite
/// and the step is not wild, else the IRLS (Gauss-Newton on sum w d^2) step. A step that
/// increases the objective (same tau) is halved.
void geometricIrls(Fitter& f, Circle& c, const CircleFitOptions& o, bool warm, double* weights, FitProgress& r) {
  Scratch& ws = f.s_;
  bool have_prev = false;
  double prev_cost = 0;
  Circle prev = c;
  Eigen::Vector3d last_step = Eigen::Vector3d::Zero();
  int halvings = 0;
  if (o.robust && o.max_iterations > 0 && !warm) f.estimateSigma(c);
  for (; r.iterations < o.max_iterations; ++r.iterations) {
    const double* dk = f.d_fresh_ ? ws.d.data() : nullptr;
    f.d_fresh_ = false;
    const bool newton = o.robust && (f.sigma_updates_ >= kSigmaUpdates || warm);
    const bool full = newton || !o.robust;
    Sums s = f.pass(full, c, dk, weights);
    if (have_prev && s.cost > prev_cost * (1 + 1e-12) + 1e-300 && halvings < 30) {
      // The last step went uphill: back off halfway along it.
      ++halvings;
      last_step *= 0.5;
      c = Circle{prev.x + last_step(0), prev.z + last_step(1), prev.r + last_step(2)};
      continue;
    }
    halvings = 0;
    Eigen::Vector3d step;
    bool ok = solveStep(s.H, s.g, step);
    if (newton) {
      Eigen::Vector3d nstep;
      if (solveStep(s.A, s.g, nstep) && (!ok || nstep.norm() <= 3 * step.norm() + 1e-300)) {
        step = nstep;
        ok = true;
      }
    }
    if (!ok) break;
    prev = c;
    prev_cost = s.cost;
    have_prev = true;
    last_step = step;
    c = Circle{c.x + step(0), c.z + step(1), c.r + step(2)};
    f.noteMove(c, prev);
    const double change = relChange(c, prev);
    if (change < o.tolerance) {
      const double tau = f.tau_;
      if (!o.robust || f.sigmaIsConsistent(c)) {
        r.converged = true;
        ++r.iterations;
        if (full && f.tau_ == tau) {
          r.last = s;
          r.have_last = true;
        }
        break;
      }
      have_prev = false;  // tau changed: objectives are not comparable
    } else if (o.robust && f.sigma_updates_ < kSigmaUpdates) {
      f.estimateSigma(c);
      have_prev = false;
    }
  }
}

}  // namespace

CircleFit circle_detail::fitFrom(const Eigen::Vector2d* p, std::size_t n, Circle c, const CircleFitOptions& o,
                                 const CircleFit* warm) {
  Fitter f(p, n, o);
  if (warm) {
    // The subset's sigma for the first (Newton) step only: the subset's circle is still a
    // fraction of sigma away, which inflates median|d| by a few percent, more than the
    // consistency check allows. Sigma on all points follows at the circle after that step.
    f.sigma_ = warm->sigma;
    f.tau_ = o.tuning * std::max(f.sigma_, o.sigma_floor * std::abs(c.r));
    f.sigma_updates_ = kSigmaUpdates - 1;
  }
  FitProgress r;
  r.converged = !o.robust && !o.geometric;  // a closed-form fit is converged by definition
  if (o.robust && !o.geometric) r.iterations = algebraicIrls(f, p, n, c, o, r.converged);
  CircleFit out;
  out.weights.resize(n);
  if (o.geometric) geometricIrls(f, c, o, warm != nullptr, out.weights.data(), r);
  out.circle = c;
  if (o.robust && f.sigma_updates_ == 0) f.estimateSigma(c);
  if (!r.have_last)
    r.last = accumulateAny(o.robust, true, p, n, c, o.weight, f.tau_, nullptr, out.weights.data());
  fillFromPass(out, r.last, f.sigma_, o.robust, n);
  out.iterations = r.iterations;
  out.converged = r.converged;
  return out;
}

}  // namespace spherecal

// SPDX-License-Identifier: BSD-3-Clause
// The cloud's sphere fit (calibration/cloud_fit.h): background planes, clusters, RANSAC with
// the Tukey sphere model, the IRLS at the certified radius and with a free radius, and the
// classification of the points that are not on the sphere.
#include "spherecal/profile/cloud_fit.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "spherecal/profile/impl/cloud_fit.hpp"
#include "spherecal/error.h"
#include "spherecal/geometry/so3.h"
#include "spherecal/sample_consensus/sac_model_tukey_sphere.h"
#include "spherecal/types.h"

namespace spherecal {

void validateCloudFitOptions(const CloudFitOptions& o) {
  const auto bad = [](const char* field, const std::string& what) {
    throw InvalidOption(field, std::string("cloud fit: ") + field + " " + what);
  };
  if (!(o.sphere_radius > 0) || !std::isfinite(o.sphere_radius))
    bad("sphere_radius", messageNumber(o.sphere_radius) + ", expected a sphere radius > 0");
  if (!(o.radius_tolerance > 0 && o.radius_tolerance < 1))
    bad("radius_tolerance", messageNumber(o.radius_tolerance) + ", expected in (0, 1)");
  if (!(o.band > 0 && o.band < 1)) bad("band", messageNumber(o.band) + ", expected in (0, 1)");
  if (o.max_planes < 0) bad("max_planes", std::to_string(o.max_planes) + ", expected >= 0");
  if (o.max_segmentation_points < 100)
    bad("max_segmentation_points", std::to_string(o.max_segmentation_points) + ", expected >= 100");
  if (o.max_ransac_iterations < 1)
    bad("max_ransac_iterations", std::to_string(o.max_ransac_iterations) + ", expected >= 1");
  if (o.min_inliers < 5) bad("min_inliers", std::to_string(o.min_inliers) + ", expected >= 5");
  if (!o.sensor_origin.allFinite()) bad("sensor_origin", "is not finite");
  if (!(o.fit.tuning > 0) || !std::isfinite(o.fit.tuning) || o.fit.max_iterations < 0 || !(o.fit.tolerance > 0))
    bad("fit", "needs tuning > 0, max_iterations >= 0 and tolerance > 0");
}

std::string CloudFitResult::summary() const {
  std::string s = std::to_string(fit.inliers) + " of " + std::to_string(points) + " points on the sphere";
  s += ", " + std::to_string(planes) + (planes == 1 ? " plane (" : " planes (") + std::to_string(plane_points) +
       " points)";
  s += ", " + std::to_string(mixed_pixels) + " mixed pixels, " + std::to_string(outliers) + " outliers, " +
       std::to_string(clutter) + " clutter; cap half-angle " + formatFixed(cap_half_angle_deg, 1) + " deg";
  return s;
}

namespace detail {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Eigen::Vector3d at(const Cloud& c, pcl::index_t i) {
  const pcl::PointXYZ& p = c[static_cast<std::size_t>(i)];
  return {p.x, p.y, p.z};
}

/// Largest-eigenvalue spread of points: 2 sqrt(lambda_max) is a disc's radius.
double patchExtent(const Cloud& c, const pcl::Indices& idx) {
  if (idx.size() < 3) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const pcl::index_t i : idx) mean += at(c, i);
  mean /= static_cast<double>(idx.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const pcl::index_t i : idx) {
    const Eigen::Vector3d v = at(c, i) - mean;
    C.noalias() += v * v.transpose();
  }
  C /= static_cast<double>(idx.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C, Eigen::EigenvaluesOnly);
  return 2.0 * std::sqrt(std::max(eig.eigenvalues()(2), 0.0));
}

struct Plane {
  Eigen::Vector4d coefficients;  ///< n.x + d = 0, |n| = 1
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// One cluster's RANSAC sphere: its centre and its inlier count in the subsample.
struct Candidate {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  std::size_t inliers = 0;
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

/// A candidate refined on the whole cloud: the fit at the certified radius and the points
/// within the band of it that the fit was made on.
struct Refined {
  SphereFit fit;
  pcl::Indices candidates;
};

std::vector<Eigen::Vector3d> positions(const Cloud& c, const pcl::Indices& idx) {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(idx.size());
  for (const pcl::index_t i : idx) pts.push_back(at(c, i));
  return pts;
}

/// Euclidean clusters of `idx` (largest first), each of at least min_size points.
std::vector<pcl::PointIndices> clustersOf(const Cloud::ConstPtr& cloud, const pcl::Indices& idx, double tolerance,
                                          std::size_t min_size) {
  auto shared = pcl::make_shared<pcl::Indices>(idx);
  auto tree = pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud, shared);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(tolerance);
  ec.setMinClusterSize(static_cast<pcl::uindex_t>(min_size));
  ec.setMaxClusterSize(std::numeric_limits<pcl::uindex_t>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  ec.setIndices(shared);
  std::vector<pcl::PointIndices> out;
  ec.extract(out);
  return out;
}

pcl::Indices largestCluster(const Cloud::ConstPtr& cloud, const pcl::Indices& idx, double tolerance,
                            std::size_t min_size) {
  std::vector<pcl::PointIndices> c = clustersOf(cloud, idx, tolerance, min_size);
  return c.empty() ? pcl::Indices{} : std::move(c.front().indices);
}

pcl::Indices withinBand(const Cloud& c, const Sphere& s, double band) {
  pcl::Indices out;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double d = (at(c, static_cast<pcl::index_t>(i)) - s.center).norm() - s.r;
    if (std::abs(d) <= band) out.push_back(static_cast<pcl::index_t>(i));
  }
  return out;
}

/// The points' own refusals: none, fewer than the fit needs, or all at one point.
void checkCloudPoints(const Cloud& cloud, const CloudFitOptions& o) {
  if (cloud.empty()) throw DegenerateData("no finite point");
  if (cloud.size() < o.min_inliers)
    throw DegenerateData("too few points for a sphere: " + std::to_string(cloud.size()) + " finite point" +
                         (cloud.size() == 1 ? "" : "s") + ", need at least " + std::to_string(o.min_inliers));
  const pcl::PointXYZ& first = cloud.front();
  if (std::all_of(cloud.begin(), cloud.end(), [&first](const pcl::PointXYZ& p) {
        return p.x == first.x && p.y == first.y && p.z == first.z;
      }))
    throw DegenerateData("all " + std::to_string(cloud.size()) + " points coincide at (" + messageNumber(first.x) +
                         ", " + messageNumber(first.y) + ", " + messageNumber(first.z) + ") mm: no sphere");
}

/// The regular subsample the segmentation runs on (deterministic: every k-th point) and the
/// sizes derived from its stride.
struct Subsample {
  pcl::IndicesPtr remaining = pcl::make_shared<pcl::Indices>();  // not yet set aside
  std::size_t min_seg = 0;                                        // a segment's least size
  double cluster_tolerance = 0;
};

Subsample subsampleOf(const Cloud& cloud, const CloudFitOptions& o) {
  Subsample s;
  const std::size_t stride = (cloud.size() + o.max_segmentation_points - 1) / o.max_segmentation_points;
  for (std::size_t i = 0; i < cloud.size(); i += stride) s.remaining->push_back(static_cast<pcl::index_t>(i));
  s.min_seg = std::max<std::size_t>(5, o.min_inliers / stride);
  // A fifth of R joins neighbours on the sphere at any sampling dense enough to fit it (the
  // subsample's spacing grows as sqrt(stride) on a surface), and parts objects set apart.
  s.cluster_tolerance = 0.2 * o.sphere_radius * std::sqrt(static_cast<double>(stride));
  return s;
}

/// Background planes, set aside from s.remaining: the largest plane left, while it is a
/// surface: its largest connected piece (a slab through scattered objects is not one) holds
/// a tenth of what is left at least and spans more than R (a patch of the sphere within the
/// band does not).
pcl::AlignedVector<Plane> removeBackgroundPlanes(const Cloud::ConstPtr& finite, Subsample& s, double band,
                                                 const CloudFitOptions& o) {
  pcl::AlignedVector<Plane> planes;
  pcl::Indices& remaining = *s.remaining;
  for (int k = 0; k < o.max_planes && remaining.size() >= s.min_seg; ++k) {
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setModelType(pcl::SACMODEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setDistanceThreshold(band);
    seg.setMaxIterations(1000);
    seg.setOptimizeCoefficients(true);
    seg.setInputCloud(finite);
    seg.setIndices(s.remaining);
    pcl::PointIndices inl;
    pcl::ModelCoefficients coeffs;
    seg.segment(inl, coeffs);
    if (inl.indices.size() < s.min_seg || coeffs.values.size() != 4) break;
    const pcl::Indices piece = largestCluster(finite, inl.indices, s.cluster_tolerance, s.min_seg);
    if (10 * piece.size() < remaining.size() || !(patchExtent(*finite, piece) > o.sphere_radius)) break;
    Plane p;
    p.coefficients = Eigen::Vector4f(coeffs.values[0], coeffs.values[1], coeffs.values[2], coeffs.values[3]).cast<double>();
    p.coefficients /= p.coefficients.head<3>().norm();
    planes.push_back(p);
    pcl::Indices keep;
    std::vector<pcl::index_t> sorted = piece;
    std::sort(sorted.begin(), sorted.end());
    std::set_difference(remaining.begin(), remaining.end(), sorted.begin(), sorted.end(), std::back_inserter(keep));
    remaining = std::move(keep);
  }
  return planes;
}

/// Sphere RANSAC in each cluster of what is left (largest first), radius limited to
/// R (1 +- tolerance): the centres proposed; counts the clusters into res.
pcl::AlignedVector<Candidate> proposeCentres(const Cloud::ConstPtr& finite, const Subsample& s, double band,
                                             const CloudFitOptions& o, CloudFitResult& res) {
  const double R = o.sphere_radius;
  const std::vector<pcl::PointIndices> clusters =
      s.remaining->size() >= s.min_seg ? clustersOf(finite, *s.remaining, s.cluster_tolerance, s.min_seg)
                                       : std::vector<pcl::PointIndices>{};
  pcl::AlignedVector<Candidate> found;
  std::size_t most = 0;
  for (const pcl::PointIndices& cl : clusters) {
    ++res.clusters;
    auto model = pcl::make_shared<SampleConsensusModelTukeySphere<pcl::PointXYZ>>(finite, cl.indices);
    model->setRadiusLimits(R * (1 - o.radius_tolerance), R * (1 + o.radius_tolerance));
    pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, band);
    ransac.setMaxIterations(o.max_ransac_iterations);
    if (!ransac.computeModel()) continue;
    Eigen::VectorXf coeffs;
    ransac.getModelCoefficients(coeffs);
    pcl::Indices inl;
    ransac.getInliers(inl);
    most = std::max(most, inl.size());
    if (inl.size() < s.min_seg) continue;
    Candidate c;
    c.center = Eigen::Vector3d(coeffs[0], coeffs[1], coeffs[2]);
    c.inliers = inl.size();
    found.push_back(c);
  }
  if (found.empty())
    throw DegenerateData("no sphere of radius " + messageNumber(R) + " +- " +
                         formatFixed(100 * o.radius_tolerance, 0) + " % found: " + std::to_string(res.clusters) +
                         " cluster" + (res.clusters == 1 ? "" : "s") + " searched after " +
                         std::to_string(res.planes) + " background plane" + (res.planes == 1 ? "" : "s") +
                         ", best " + std::to_string(most) + " of " + std::to_string(s.remaining->size()) +
                         " sampled points within " + messageNumber(band) + " of a sphere, need " +
                         std::to_string(s.min_seg));
  return found;
}

/// Each cluster's sphere only proposes a centre: the IRLS at the certified radius on every
/// point of the whole cloud within the band, twice (the second band about the refined
/// sphere), and the candidate whose fit keeps the most inliers is the sphere. The whole
/// cloud, because a background plane cut at the band may have taken part of the sphere with
/// it (a plane facing the sensor through the sphere's front), leaving the rest of the sphere
/// as clusters whose own spheres are wrong.
Refined chooseSphere(const Cloud& cloud, const pcl::AlignedVector<Candidate>& found, double band,
                     const CloudFitOptions& o) {
  const double R = o.sphere_radius;
  SphereFitOptions fixed = o.fit;
  fixed.fixed_radius = R;
  const auto refine = [&](const Eigen::Vector3d& start) {
    Sphere s;
    s.center = start;
    s.r = R;
    Refined out;
    for (int round = 0; round < 2; ++round) {
      out.candidates = withinBand(cloud, s, band);
      if (out.candidates.size() < o.min_inliers)
        throw DegenerateData("the sphere found holds " + std::to_string(out.candidates.size()) + " points within " +
                             messageNumber(band) + " of its surface, need at least " + std::to_string(o.min_inliers));
      out.fit = fitSphere(positions(cloud, out.candidates), s, fixed);
      s = out.fit.sphere;
    }
    return out;
  };
  std::optional<Refined> chosen;
  std::string why;
  for (const Candidate& c : found) {
    try {
      Refined r = refine(c.center);
      if (!chosen || r.fit.inliers > chosen->fit.inliers) chosen = std::move(r);
    } catch (const DegenerateData& e) {
      if (why.empty()) why = e.what();
    }
  }
  if (!chosen) throw DegenerateData(why);
  return std::move(*chosen);
}

/// The points must fix a sphere's size to the tolerance (a patch far smaller than the sphere,
/// e.g. metres read as millimetres, fits any large radius), and that size must be R's.
void checkFreeRadius(const SphereFit& free, const CloudFitOptions& o) {
  const double R = o.sphere_radius;
  const double r_free = free.sphere.r;
  const double sd_free = std::sqrt(std::max(free.covariance(3, 3), 0.0));
  if (!(sd_free <= o.radius_tolerance * R))
    throw DegenerateData("the points do not fix a sphere of radius " + messageNumber(R) + ": free radius " +
                         messageNumber(r_free) + " +- " + messageNumber(sd_free) + " (1 sd) over " +
                         std::to_string(free.inliers) + " points: a patch too small for that sphere (check the units)");
  if (!(std::abs(r_free - R) <= o.radius_tolerance * R))
    throw DegenerateData("no sphere of radius " + messageNumber(R) + " +- " +
                         formatFixed(100 * o.radius_tolerance, 0) + " %: the sphere segmented has radius " +
                         messageNumber(r_free) + " (free fit of " + std::to_string(free.inliers) + " points)");
}

/// Every point not on the sphere as a plane point, a mixed pixel or clutter; the sphere's
/// inliers into res.inliers (indices of the original cloud).
void classifyPoints(const Cloud& cloud, const pcl::Indices& original, const pcl::Indices& cand,
                    const pcl::AlignedVector<Plane>& planes, double band, const CloudFitOptions& o,
                    CloudFitResult& res) {
  const double R = o.sphere_radius;
  std::vector<char> on_sphere(cloud.size(), 0);
  for (std::size_t k = 0; k < cand.size(); ++k)
    if (res.fit.weights[k] > 0) {
      on_sphere[static_cast<std::size_t>(cand[k])] = 1;
      res.inliers.push_back(original[static_cast<std::size_t>(cand[k])]);
    }
  res.outliers = res.candidates - res.fit.inliers;
  const Eigen::Vector3d c = res.fit.sphere.center;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (on_sphere[i]) continue;
    const Eigen::Vector3d p = at(cloud, static_cast<pcl::index_t>(i));
    bool plane = false;
    for (const Plane& pl : planes) plane = plane || std::abs(pl.coefficients.head<3>().dot(p) + pl.coefficients(3)) <= band;
    if (plane) {
      ++res.plane_points;
      continue;
    }
    // The ray from the sensor through p: its distance to the centre near R (the silhouette)
    // and p not in front of the sphere's nearest point along it.
    const Eigen::Vector3d ray = p - o.sensor_origin;
    const double len = ray.norm();
    if (len > 0) {
      const Eigen::Vector3d u = ray / len;
      const double along = (c - o.sensor_origin).dot(u);
      const double miss = ((c - o.sensor_origin) - along * u).norm();
      if (std::abs(miss - R) <= band && len >= along - R) {
        ++res.mixed_pixels;
        continue;
      }
    }
    if (std::abs((p - c).norm() - R) > band) ++res.clutter;
  }
}

/// The cap covered: the 95th percentile of the angles to the inliers' mean direction
/// (res.cap_half_angle_deg, left as it is when the inliers give no direction).
void capCovered(const std::vector<Eigen::Vector3d>& cand_pts, CloudFitResult& res) {
  const Eigen::Vector3d c = res.fit.sphere.center;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> dirs;
  for (std::size_t k = 0; k < cand_pts.size(); ++k)
    if (res.fit.weights[k] > 0) {
      const Eigen::Vector3d v = (cand_pts[k] - c).normalized();
      dirs.push_back(v);
      mean += v;
    }
  if (mean.norm() > 0) {
    mean.normalize();
    std::vector<double> ang;
    ang.reserve(dirs.size());
    for (const Eigen::Vector3d& v : dirs) ang.push_back(radToDeg(std::acos(std::clamp(v.dot(mean), -1.0, 1.0))));
    const std::size_t q = std::min(ang.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(ang.size())));
    std::nth_element(ang.begin(), ang.begin() + static_cast<std::ptrdiff_t>(q), ang.end());
    res.cap_half_angle_deg = ang[q];
  }
}

}  // namespace

CloudFitResult fitFiniteCloud(const Cloud::ConstPtr& finite, const pcl::Indices& original, const CloudFitOptions& o) {
  const Cloud& cloud = *finite;
  const double band = o.band * o.sphere_radius;
  CloudFitResult res;
  res.points = cloud.size();
  checkCloudPoints(cloud, o);
  Subsample s = subsampleOf(cloud, o);
  const pcl::AlignedVector<Plane> planes = removeBackgroundPlanes(finite, s, band, o);
  res.planes = static_cast<int>(planes.size());
  const pcl::AlignedVector<Candidate> found = proposeCentres(finite, s, band, o, res);
  Refined chosen = chooseSphere(cloud, found, band, o);
  res.fit = std::move(chosen.fit);
  const pcl::Indices cand = std::move(chosen.candidates);
  res.candidates = cand.size();
  if (res.fit.inliers < o.min_inliers)
    throw DegenerateData("the sphere's fit kept " + std::to_string(res.fit.inliers) + " inliers, need at least " +
                         std::to_string(o.min_inliers));
  SphereFitOptions free_options = o.fit;
  free_options.fixed_radius = 0;
  const std::vector<Eigen::Vector3d> cand_pts = positions(cloud, cand);
  res.free = fitSphere(cand_pts, res.fit.sphere, free_options);
  checkFreeRadius(res.free, o);
  classifyPoints(cloud, original, cand, planes, band, o, res);
  capCovered(cand_pts, res);
  return res;
}

}  // namespace detail
}  // namespace spherecal

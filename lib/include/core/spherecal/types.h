// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Vocabulary shared by every room: setups, roles, sides, point-type list.
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/StdVector>

/// The point types our PCL-style class templates (the filters, the Tukey sample-consensus
/// models and segmentation, the paired transformation estimations) are explicitly
/// instantiated for. The function templates over the point type (fitProfile, fitCloud,
/// transformProfile, extractProfilePoints) are defined in their headers: any type with x, y, z.
#define SPHERECAL_POINT_TYPES (pcl::PointXYZ)(pcl::PointXYZI)

namespace pcl {
struct PointXYZ;
struct PointXYZI;
}  // namespace pcl

namespace spherecal {
/// Whether PointT is one of SPHERECAL_POINT_TYPES (the list above: the library's explicit
/// instantiations over it stop at SPHERECAL_REQUIRE_PRECOMPILED_POINT when the two disagree).
template <typename PointT>
constexpr bool kPrecompiledPoint = std::is_same_v<PointT, pcl::PointXYZ> || std::is_same_v<PointT, pcl::PointXYZI>;
}  // namespace spherecal

/// In a class template over the point type: a readable compile error for a type the library
/// is not compiled for (without it, the link fails with undefined references), unless the
/// embedder defines PCL_NO_PRECOMPILE (then the header includes the template's definitions,
/// as PCL's own headers do).
#ifdef PCL_NO_PRECOMPILE
#define SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT) static_assert(true, "")
#define SPHERECAL_REQUIRE_PRECOMPILED_SCALAR(Scalar) static_assert(true, "")
#else
#define SPHERECAL_REQUIRE_PRECOMPILED_SCALAR(Scalar)                                                          \
  static_assert(std::is_same_v<Scalar, float> || std::is_same_v<Scalar, double>,                              \
                "spherecal's transformation estimations are compiled for Scalar float and double only: for "   \
                "another, #define PCL_NO_PRECOMPILE before the first PCL or spherecal include")
#define SPHERECAL_REQUIRE_PRECOMPILED_POINT(PointT)                                                           \
  static_assert(::spherecal::kPrecompiledPoint<PointT>,                                                       \
                "spherecal's class templates are compiled for pcl::PointXYZ and pcl::PointXYZI only: for "     \
                "another point type, #define PCL_NO_PRECOMPILE before the first PCL or spherecal include "      \
                "(README, \"Embedding the library\")")
#endif

namespace spherecal {

/// Library version, "MAJOR.MINOR.PATCH".
const char* version();

/// Which frame is fixed in the cell (see formats.md, "Frames and the two setups").
enum class Setup {
  EyeToHand,  ///< scanner fixed, sphere on the flange; unknown T_BC, sphere centre p_E
  EyeInHand,  ///< scanner on the flange, sphere fixed; unknown T_EC, sphere centre p_B
};

/// Whether a sample is used for the solve or only to check it.
enum class Role { Calibrate, Verify };

/// Side of the laser plane holding the sphere centre: Plus (+y), Minus (-y), or Auto (decide
/// from data). The enumerator values are the sign of the centre's y for the decided sides.
enum class Side { Minus = -1, Auto = 0, Plus = +1 };
constexpr Side kSideAuto = Side::Auto;  ///< the same as Side::Auto (older spelling)

/// The sign of a decided side: +1.0 for Side::Plus, -1.0 for Side::Minus. Side::Auto has no
/// sign (a side must be decided first, e.g. by the solver); for it, or for a value outside the
/// enumerators, it throws std::logic_error: passing one is a bug in the caller, not bad input.
double sign(Side side);

std::string toString(Setup setup);    ///< "eye-to-hand" | "eye-in-hand"
std::string toString(Role role);      ///< "calibrate" | "verify"
std::string sideToString(Side side);  ///< "+y" | "-y" | "auto"
/// Parse the spec's spellings; throw InvalidInput naming `what` (e.g. "dataset.yaml: setup").
Setup parseSetup(const std::string& text, const std::string& what);
Role parseRole(const std::string& text, const std::string& what);
Side parseSide(const std::string& text, const std::string& what, bool allow_auto);

/// std::vector of fixed-size vectorizable Eigen types.
template <typename T>
using AlignedVector = std::vector<T, Eigen::aligned_allocator<T>>;

}  // namespace spherecal

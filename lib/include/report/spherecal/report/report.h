// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file The calibration report (`spherecal report`, `calibrate --report`) and the batch
/// index with drift plots (`batch --report`, `report --summary`): one self-contained HTML
/// file each (data and the plotting library inlined; see report/html.h and docs/report.md).
///
/// \code
///   spherecal::CalibrationResult res = spherecal::readResult("cell.result.yaml");
///   spherecal::Dataset ds = spherecal::loadDataset("cell/dataset.yaml");   // optional
///   spherecal::writeCalibrationReport(res, &ds, "cell.html", {});
/// \endcode
///
/// Thread safety: the functions keep no state; they may run concurrently.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "spherecal/calibration/batch.h"
#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"

namespace spherecal {

struct ReportOptions {
  std::filesystem::path vega_dir;  ///< empty: defaultVegaDir()
  /// Thumbnails draw at most this many points per profile (evenly subsampled, every
  /// class kept); the enlarged view draws all of them.
  std::size_t thumbnail_points = 160;
  std::string title;               ///< empty: "Calibration report: <dataset>"
  std::string back_link;           ///< non-empty: a link "back to the index" (relative URL)
  /// Non-empty: load the plotting library from this relative URL (HtmlPage::vega_src) instead
  /// of inlining it; the batch report's pages share one copy.
  std::string vega_src;
  /// Threads redoing the scans' fits (0: one per hardware thread); the page is the same.
  unsigned jobs = 0;
  /// How the page asks for the dataset where a section needs it (no dataset given): the
  /// front end's spelling, e.g. the CLI's "--dataset MANIFEST". The default names none.
  std::string dataset_hint = "the dataset manifest";
};

/// How each point of one profile was used, from the indices fitProfile returns: an inlier
/// (weight > 0 in the final fit), an outlier (kept for the fit, weight 0) or trimmed (not
/// kept: an arc end, a point far from the consensus circle, a non-finite point).
enum class PointClass { Inlier, Outlier, Trimmed };

struct ProfileView {
  std::string scan;
  bool fitted = false;
  std::string reason;             ///< why the fit failed (fitted == false)
  std::vector<float> x, z;        ///< every finite point, mm
  std::vector<PointClass> cls;    ///< per point
  double cx = 0, cz = 0, r = 0;   ///< fitted circle, mm
  double rms = 0;                 ///< of the inliers' distances to the circle, mm
  std::size_t points = 0, used_points = 0, inliers = 0;
};

/// Re-run the profile fit of `result.method` on each scan of `dataset` (the report's
/// profile panels). Profiles that cannot be read throw (IoError / InvalidInput naming the
/// file); profiles that cannot be fitted come back with `fitted == false` and the reason.
/// `jobs`: threads refitting the scans (0: one per hardware thread); the views are the same.
std::vector<ProfileView> profileViews(const CalibrationResult& result, const Dataset& dataset, unsigned jobs = 0);

/// The report page. `dataset` (may be null) adds the per-profile panels, the pose
/// coverage's orientations and the dataset's robot convention. Results written before the
/// report's keys existed render without the parts they lack (each says so).
/// \throws IoError when the plotting library is missing, InvalidInput/IoError from the scans.
std::string renderCalibrationReport(const CalibrationResult& result, const Dataset* dataset,
                                    const ReportOptions& options);
/// Same, written atomically. \throws IoError.
void writeCalibrationReport(const CalibrationResult& result, const Dataset* dataset,
                            const std::filesystem::path& path, const ReportOptions& options);

/// Options of the batch index.
struct BatchReportOptions {
  ReportOptions report;            ///< per-dataset reports
  /// Dataset (summary `dataset` column) whose transform is the drift reference; empty:
  /// the earliest dated ok dataset.
  std::string reference;
  bool dataset_reports = true;     ///< also write one report per ok/skipped dataset
  /// Folder the summary's `dataset` paths are relative to (batch ROOT), to find the
  /// manifests for dates and profiles; empty: each result's `dataset` key as written.
  std::filesystem::path root;
  /// Folder the summary's `result` paths are relative to (batch OUT); empty: the summary's
  /// own folder, which is OUT unless the summary was written elsewhere (`--summary FILE`).
  std::filesystem::path results;
  /// Threads writing the dataset pages; 0: one per hardware thread (batch --report passes
  /// its --jobs). The pages are the same whatever the count.
  unsigned jobs = 0;
};

struct BatchReportSummary {
  std::size_t datasets = 0;        ///< rows of the summary
  std::size_t reports = 0;         ///< per-dataset reports written
  std::vector<std::string> warnings;  ///< datasets whose report could not be made, and why
};

/// Makes the batch report's folder `dir` (and its parents). \throws IoError when it cannot be
/// made (a path through a file): writeBatchReport calls it before any page, `batch --report`
/// before any dataset.
void makeReportFolder(const std::filesystem::path& dir);

/// Write `dir/index.html` (status, residuals, links, drift plots) and, unless disabled,
/// `dir/<dataset path>.html` per dataset with a result, from a batch summary CSV (results
/// resolved relative to the summary's folder). A dataset whose report fails is listed with
/// the reason in the index and in the returned warnings; it does not stop the others.
/// \throws IoError, InvalidInput for an unreadable summary or a missing plotting library.
BatchReportSummary writeBatchReport(const std::filesystem::path& summary_csv,
                                    const std::filesystem::path& dir,
                                    const BatchReportOptions& options);

}  // namespace spherecal

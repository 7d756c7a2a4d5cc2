// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Human-readable summaries of results on stdout, shared by calibrate/verify.
#include <ostream>

#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"

namespace spherecal::cli {

void printSummary(std::ostream& out, const CalibrationResult& result);
/// Transform and sphere-centre error versus a simulator's truth, and the true calibration
/// error (distance of predicted sphere centres) over the dataset's own poses.
void printTruthComparison(std::ostream& out, const CalibrationResult& result, const SimTruth& truth);

}  // namespace spherecal::cli

// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// \file Human-readable summaries of results on stdout, shared by calibrate/verify.
#include <ostream>

#include "spherecal/io/dataset.h"
#include "spherecal/io/result.h"
#include "spherecal/sim/simulator.h"

namespace spherecal::cli {

void printSummary(std::ostream& out, const CalibrationResult& result);
/// What a pose is of and in, from the manifest's poses.tool / poses.frame (a result's
/// pose_tool / pose_frame): "TCP of UTOOL 4" or "flange"; "UFRAME 1" or "base".
std::string poseToolName(const std::string& tool);
std::string poseFrameName(const std::string& frame);
/// The calibration must be relative to the frames the manifest's poses are in (a result
/// relative to the TCP of UTOOL 4 maps only poses of that TCP). \throws InvalidInput naming both.
void requireSameFrames(const CalibrationResult& result, const Dataset& dataset, const std::string& calibration,
                       const std::string& manifest);
/// Transform and sphere-centre error versus a simulator's truth, and the true calibration
/// error (distance of predicted sphere centres) over the dataset's own poses.
void printTruthComparison(std::ostream& out, const CalibrationResult& result, const SimTruth& truth);

}  // namespace spherecal::cli

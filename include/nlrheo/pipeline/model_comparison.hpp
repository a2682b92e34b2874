#pragma once
/// The report's side-by-side section for groups calibrated with `model = "both"` (issue 17):
/// every DEM profile's misfit under the calibrated gradient law and the calibrated NGF (rms of
/// u over the compared bins, chi2 per point; predict.cpp), and one verdict line per group: which
/// model predicts the DEM better, by how much (mean chi2 per point), and where (below yield,
/// Y_b < 0.95; near yield; above yield, Y_b > 1.05; and at the bulk edge next to the buffers,
/// |z| > H/2 - 3 d).
#include <sstream>

#include "nlrheo/pipeline/report.hpp"

namespace nlrheo::pipeline {

/// Appends the section to `md` when some group has NGF predictions; nothing otherwise.
void model_comparison_section(std::ostringstream& md, const ReportInput& in);

}  // namespace nlrheo::pipeline

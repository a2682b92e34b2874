#pragma once
/// The mu_c side-by-side table of an incline group (group.mu_c_table; calibration/mu_c_table.hpp,
/// docs/outputs.md#mu-c-table): the listed calibrations' mu(I) fits beside the group's own
/// threshold fit, written to <group>/mu_c_table.json and as a section of report.md.
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "nlrheo/pipeline/campaign_file.hpp"

namespace nlrheo::pipeline {

/// The table of g.mu_c_table's calibrations and the threshold fit `threshold_fit` (a
/// threshold_fit.json; left out when it holds "error"), written to `group_dir`/mu_c_table.json
/// unless group_dir is empty. InputError naming the file that cannot be read or tabulated.
nlohmann::json incline_mu_c_table(const CampaignGroup& g, const nlohmann::json& threshold_fit,
                                  const std::filesystem::path& group_dir);

/// The table's section of report.md: one row per law (mu_c, I range, lowest I measured) and
/// every law's mu(I) at every data set's lowest I beside the measured mu there.
void mu_c_table_detail(std::ostringstream& md, const nlohmann::json& table);

}  // namespace nlrheo::pipeline

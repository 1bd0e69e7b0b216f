// The summary of a batch folder (batch_report.json / batch_report.md): per actor, take and
// target the jobs' state and time (Snakemake benchmark files), per take the tracking residuals,
// flagged frames and chunk-border continuity (track and motion-join reports), and every failed
// job with its log and facerig's error line. Read from the folder's files alone, so it is
// written whether the run succeeded or not (the Snakefile's onsuccess / onerror).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace facerig {

/// `facerig.batch_report` of the batch folder `out` (its config.json gives the jobs).
/// Throws IoError when `out` has no config.json, InvalidInput when it is not a batch config.
nlohmann::json BatchReport(const std::string& out);

/// The report as Markdown tables.
std::string BatchReportMarkdown(const nlohmann::json& report);

}  // namespace facerig

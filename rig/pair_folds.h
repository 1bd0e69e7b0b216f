// Cross-validation folds over named shapes that keep a left/right pair in one fold: names
// that differ only in side tokens (L / R / Left / Right, as "_"-, "-", "."-, " "- or
// camelCase-separated words; "browDown_L" ~ "browDown_R", "mouthLeft" ~ "mouthRight") form
// one group, and groups are dealt to folds whole. Frames of a take fold in contiguous runs.
#pragma once

#include <string>
#include <vector>

namespace facerig {

/// The name with every side token replaced by "*", lower-cased ("browdown_*").
std::string SideFreeName(const std::string& name);

/// Fold (0..folds-1) of each name: groups by SideFreeName, largest first (ties by key), each
/// to the fold holding the fewest shapes so far (ties: the lowest fold). Deterministic.
/// `folds` is capped at the number of groups; with a single group every shape is its own.
/// Names that are all one prefix and a number (f0000, f0001, ...: frames of a take, whose
/// neighbours are near copies) are dealt in contiguous runs of frame number instead.
/// Returns the folds actually used in *used (>= 1).
std::vector<int> PairedFolds(const std::vector<std::string>& names, int folds, int* used);

}  // namespace facerig

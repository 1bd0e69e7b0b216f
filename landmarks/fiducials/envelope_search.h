// Searches along an envelope (landmarks/face_frame.h: a plane section's front, binned) shared by
// the fiducial detectors: extremes, the first peak or valley of a walk, a section's crest and
// bends. Head frame, mm.
#pragma once

#include <cmath>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "landmarks/face_frame.h"

namespace facerig::fiducials {

// Argmin / argmax over envelope parameters in [lo, hi] of a function; NaN skipped.
template <class Fn>
inline std::optional<double> ArgBest(const Envelope& e, double lo, double hi, bool maximum,
                                     Fn fn) {
  std::optional<double> best_t;
  double best = maximum ? -std::numeric_limits<double>::infinity()
                        : std::numeric_limits<double>::infinity();
  for (int i = std::max(0, e.index(lo)); i < e.size() && e.param(i) <= hi; ++i) {
    const double t = e.param(i);
    if (t < lo) continue;
    const double v = fn(t);
    if (std::isnan(v)) continue;
    if (maximum ? v > best : v < best) {
      best = v;
      best_t = t;
    }
  }
  return best_t;
}

// Walks an envelope from t0 toward t_end (either direction) and returns the parameter of the
// first peak (maximum = true) or valley: the running extreme once the depth has come back by
// `hysteresis` mm from it. NaN bins (holes) are skipped. nullopt when the walk reaches t_end
// without turning (a monotone stretch has no peak).
std::optional<double> WalkExtreme(const Envelope& e, double t0, double t_end, bool maximum,
                                  double hysteresis);

// The crest of a horizontal section's front: the vertex of z = a t^2 + b t + c (+ slope t)
// least-squares fitted to the envelope's defined bins, t = param - x0, as an offset from x0.
// nullopt with fewer than `min_bins` bins or an arc that does not bow forward (a > -1e-3).
std::optional<double> EnvelopeCrest(const Envelope& e, double x0, double slope, int min_bins);

// A section's bend at envelope bin i: the Menger curvature (1/mm, > 0 concave) in the (x, z)
// plane of the points k bins either side and i; nullopt where one is out of range or empty.
std::optional<double> SectionBend(const Envelope& e, int i, int k);

// A bend counts toward an alar wall's foot from this share of the section's largest bend and
// this curvature (1/mm) up.
constexpr double kMedialBendShareOfLargest = 0.5;
constexpr double kMedialBendMinPerMm = 0.08;

// Of (bin, bend) pairs in bin order, the bin of the most medial (side * bin smallest) local
// maximum of at least kMedialBendShareOfLargest of the largest bend and kMedialBendMinPerMm:
// an alar section's wall foot (a bend nearer the midline than the crease's outer edge); -1
// where none.
int MostMedialBend(const std::vector<std::pair<int, double>>& bend, int side);

}  // namespace facerig::fiducials

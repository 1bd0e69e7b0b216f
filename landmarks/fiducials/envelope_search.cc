#include "landmarks/fiducials/envelope_search.h"

#include <algorithm>
#include <cmath>

namespace facerig::fiducials {

std::optional<double> WalkExtreme(const Envelope& e, double t0, double t_end, bool maximum,
                                  double hysteresis) {
  const double step = t_end >= t0 ? e.bin : -e.bin;
  std::optional<double> best_t;
  double best = 0.0;
  for (double t = t0; step > 0 ? t <= t_end : t >= t_end; t += step) {
    const double z = e.at(t);
    if (std::isnan(z)) continue;
    if (!best_t || (maximum ? z > best : z < best)) {
      best = z;
      best_t = t;
    } else if (maximum ? z < best - hysteresis : z > best + hysteresis) {
      return best_t;
    }
  }
  return std::nullopt;
}

std::optional<double> EnvelopeCrest(const Envelope& e, double x0, double slope, int min_bins) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i = 0; i < e.size(); ++i) {
    if (std::isnan(e.z[i])) continue;
    const double t = e.param(i) - x0;
    const Eigen::Vector3d b(t * t, t, 1.0);
    A += b * b.transpose();
    rhs += b * (e.z[i] - slope * t);
    ++n;
  }
  if (n < min_bins) return std::nullopt;
  const Eigen::Vector3d c = A.ldlt().solve(rhs);
  if (!(c[0] < -1e-3)) return std::nullopt;
  return -c[1] / (2.0 * c[0]);
}

std::optional<double> SectionBend(const Envelope& e, int i, int k) {
  if (i - k < 0 || i + k >= e.size()) return std::nullopt;
  const Eigen::Vector3d &pa = e.p[i - k], &pb = e.p[i], &pc = e.p[i + k];
  if (std::isnan(pa.x()) || std::isnan(pb.x()) || std::isnan(pc.x())) return std::nullopt;
  const Eigen::Vector2d ab(pb.x() - pa.x(), pb.z() - pa.z()),
      bc(pc.x() - pb.x(), pc.z() - pb.z()), ac(pc.x() - pa.x(), pc.z() - pa.z());
  return 2 * (ab.x() * bc.y() - ab.y() * bc.x()) / (ab.norm() * bc.norm() * ac.norm());
}

int MostMedialBend(const std::vector<std::pair<int, double>>& bend, int side) {
  double bmax = 0.0;
  for (const auto& [i, b] : bend) bmax = std::max(bmax, b);
  int foot = -1;
  for (size_t j = 0; j < bend.size(); ++j) {
    const double b = bend[j].second;
    if (b < kMedialBendShareOfLargest * bmax || b < kMedialBendMinPerMm) continue;
    if ((j > 0 && bend[j - 1].second > b) || (j + 1 < bend.size() && bend[j + 1].second > b))
      continue;
    if (foot < 0 || side * bend[j].first < side * foot) foot = bend[j].first;
  }
  return foot;
}

}  // namespace facerig::fiducials

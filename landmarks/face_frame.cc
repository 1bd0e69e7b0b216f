#include "landmarks/face_frame.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/errors.h"
#include "landmarks/curvature.h"

namespace facerig {
namespace {

// Deterministic evenly spread subsample of vertex indices (only vertices used by a face).
std::vector<int> SampleVertices(const Mesh& mesh, int count) {
  std::vector<char> used(mesh.num_vertices(), 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) used[mesh.F(f, k)] = 1;
  std::vector<int> ids;
  for (int i = 0; i < mesh.num_vertices(); ++i)
    if (used[i]) ids.push_back(i);
  if (static_cast<int>(ids.size()) <= count) return ids;
  std::vector<int> out;
  out.reserve(count);
  const double step = static_cast<double>(ids.size()) / count;
  for (int k = 0; k < count; ++k) out.push_back(ids[static_cast<size_t>(k * step)]);
  return out;
}

void Perpendiculars(const Eigen::Vector3d& f, Eigen::Vector3d* a, Eigen::Vector3d* b) {
  *a = (std::abs(f.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(f);
  a->normalize();
  *b = f.cross(*a);
}

// Ring protrusion of the most protruding sample along f (see header). Returns the score (mm)
// and the tip index into `pts`.
double RingProtrusion(const RowMatrixX3d& pts, const Eigen::Vector3d& f, int* tip_out) {
  const int n = static_cast<int>(pts.rows());
  int tip = 0;
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double d = pts.row(i).dot(f);
    if (d > best) {
      best = d;
      tip = i;
    }
  }
  *tip_out = tip;
  Eigen::Vector3d a, b;
  Perpendiculars(f, &a, &b);
  const Eigen::Vector3d t = pts.row(tip).transpose();
  constexpr int kSectors = 12;
  double sector_min[kSectors];
  for (double& s : sector_min) s = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d = pts.row(i).transpose() - t;
    const double z = d.dot(f);
    const double x = d.dot(a), y = d.dot(b);
    const double l2 = x * x + y * y;
    if (l2 < 22.0 * 22.0 || l2 > 32.0 * 32.0) continue;
    int k = static_cast<int>(std::floor((std::atan2(y, x) + M_PI) / (2 * M_PI) * kSectors));
    k = std::clamp(k, 0, kSectors - 1);
    sector_min[k] = std::min(sector_min[k], -z);
  }
  std::vector<double> v(sector_min, sector_min + kSectors);
  for (double& x : v)
    if (!std::isfinite(x)) x = 0.0;  // nothing there: not a protrusion on that side
  std::sort(v.begin(), v.end());
  // Demand a fall on (nearly) every side, but a nose-sized one: the end of a tube (a neck
  // cut, a scan's rim seen edge-on) falls far more than 45 mm on most sides.
  if (v[8] > 45.0) return 0.0;
  return v[2];
}

struct Plane {
  Eigen::Vector3d p, n;
};

Eigen::Vector3d Reflect(const Eigen::Vector3d& q, const Plane& pl) {
  return q - 2.0 * (q - pl.p).dot(pl.n) * pl.n;
}

// Mean (capped) distance from the reflected region to the surface samples.
double MirrorScore(const RowMatrixX3d& pts, const std::vector<int>& region, const PointGrid& grid,
                   const Plane& pl, double cap) {
  double sum = 0.0;
  for (int i : region) {
    double d;
    grid.Nearest(Reflect(pts.row(i).transpose(), pl), cap, &d);
    sum += std::min(d, cap);
  }
  return region.empty() ? cap : sum / region.size();
}

}  // namespace

// Points of the section of the mesh (head-frame vertices H) by the plane H(:, axis) = value,
// sampled every `step` mm along each triangle's crossing segment.
std::vector<Eigen::Vector3d> PlaneSection(const RowMatrixX3d& H, const RowMatrixX3i& F, int axis,
                                          double value, double step, const Eigen::Vector3d& lo,
                                          const Eigen::Vector3d& hi) {
  std::vector<Eigen::Vector3d> out;
  for (int f = 0; f < F.rows(); ++f) {
    double h[3];
    Eigen::Vector3d p[3];
    bool in_box = false;
    for (int k = 0; k < 3; ++k) {
      p[k] = H.row(F(f, k)).transpose();
      h[k] = p[k][axis] - value;
      if ((p[k].array() >= lo.array()).all() && (p[k].array() <= hi.array()).all()) in_box = true;
    }
    if (!in_box) continue;
    Eigen::Vector3d e[2];
    int ne = 0;
    for (int k = 0; k < 3 && ne < 2; ++k) {
      const int a = k, b = (k + 1) % 3;
      const bool sa = h[a] >= 0, sb = h[b] >= 0;
      if (sa == sb) continue;
      const double t = h[a] / (h[a] - h[b]);
      e[ne++] = p[a] + t * (p[b] - p[a]);
    }
    if (ne < 2) continue;
    const double len = (e[1] - e[0]).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int i = 0; i <= n; ++i) out.push_back(e[0] + (e[1] - e[0]) * (double(i) / n));
  }
  return out;
}

double Envelope::at(double t) const {
  const int i = index(t);
  return (i >= 0 && i < size()) ? z[i] : std::numeric_limits<double>::quiet_NaN();
}

Envelope MakeEnvelope(const std::vector<Eigen::Vector3d>& pts, int param, int depth, double lo,
                      double hi, double bin) {
  Envelope e;
  e.start = lo;
  e.bin = bin;
  const int n = static_cast<int>(std::ceil((hi - lo) / bin));
  e.z.assign(n, std::numeric_limits<double>::quiet_NaN());
  e.p.assign(n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  for (const auto& q : pts) {
    const int i = e.index(q[param]);
    if (i < 0 || i >= n) continue;
    if (std::isnan(e.z[i]) || q[depth] > e.z[i]) {
      e.z[i] = q[depth];
      e.p[i] = q;
    }
  }
  return e;
}

// Concavity D_w(t) = z(t) - (z(t - w) + z(t + w)) / 2 (negative in a groove).
double Concavity(const Envelope& e, double t, double w) {
  const double a = e.at(t), b = e.at(t - w), c = e.at(t + w);
  if (std::isnan(a) || std::isnan(b) || std::isnan(c)) return std::numeric_limits<double>::quiet_NaN();
  return a - 0.5 * (b + c);
}

bool FaceFrameOptions::Check() const {
  return mm_per_unit >= 0.0 && std::isfinite(mm_per_unit) && num_directions >= 50 &&
         num_samples >= 500;
}

Eigen::Vector3d FaceFrame::ToHead(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = (p - origin) * mm_per_unit;
  return Eigen::Vector3d(d.dot(left), d.dot(up), d.dot(forward));
}

Eigen::Vector3d FaceFrame::FromHead(const Eigen::Vector3d& h) const {
  return origin + (h.x() * left + h.y() * up + h.z() * forward) / mm_per_unit;
}

Eigen::Vector3d FaceFrame::DirFromHead(const Eigen::Vector3d& d) const {
  return (d.x() * left + d.y() * up + d.z() * forward).normalized();
}

RowMatrixX3d ToHeadFrame(const Mesh& mesh, const FaceFrame& frame) {
  RowMatrixX3d H(mesh.num_vertices(), 3);
  for (int i = 0; i < mesh.num_vertices(); ++i)
    H.row(i) = frame.ToHead(mesh.V.row(i).transpose()).transpose();
  return H;
}

double EstimateMmPerUnit(const Mesh& mesh) {
  if (mesh.num_vertices() == 0) {
    throw InvalidInput("mesh has no vertices, EstimateMmPerUnit; pass a face mesh");
  }
  const auto [lo, hi] = BoundingBox(mesh);
  const double diag = (hi - lo).norm();
  if (!(diag > 0.0)) {
    throw InvalidInput("mesh has zero extent, EstimateMmPerUnit; pass a face mesh");
  }
  return std::pow(10.0, std::round(std::log10(250.0 / diag)));
}

namespace {
void FinishFrame(const Mesh& mesh, const RowMatrixX3d& P, const RowMatrixX3d& S,
                 Eigen::Vector3d f, Eigen::Vector3d tip, double snap_radius_mm, int pitch_rounds,
                 FaceFrame* out);
}  // namespace

FaceFrame EstimateFaceFrame(const Mesh& mesh, const FaceFrameOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid face frame options, EstimateFaceFrame; mm_per_unit >= 0, num_directions >= "
        "50, num_samples >= 500");
  }
  if (mesh.num_faces() == 0) {
    throw InvalidInput("mesh has no faces, EstimateFaceFrame; pass a triangle face mesh");
  }
  FaceFrame frame;
  frame.mm_per_unit = options.mm_per_unit > 0.0 ? options.mm_per_unit : EstimateMmPerUnit(mesh);
  const double s = frame.mm_per_unit;
  // Everything below in mm, in the mesh's axes.
  const RowMatrixX3d P = mesh.V * s;
  const std::vector<int> sample_ids = SampleVertices(mesh, options.num_samples);
  RowMatrixX3d S(sample_ids.size(), 3);
  for (size_t i = 0; i < sample_ids.size(); ++i) S.row(i) = P.row(sample_ids[i]);

  // (2) forward by ring protrusion over a Fibonacci sphere.
  double best_score = -1.0;
  Eigen::Vector3d f = Eigen::Vector3d::UnitZ();
  const int nd = options.num_directions;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < nd; ++k) {
    const double z = 1.0 - 2.0 * (k + 0.5) / nd;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d d(r * std::cos(golden * k), r * std::sin(golden * k), z);
    int tip;
    const double sc = RingProtrusion(S, d, &tip);
    if (sc > best_score) {
      best_score = sc;
      f = d;
    }
  }
  // Local refinement of the direction (finer steps around the best).
  for (double step : {0.08, 0.04, 0.02}) {
    bool improved = true;
    while (improved) {
      improved = false;
      Eigen::Vector3d a, b;
      Perpendiculars(f, &a, &b);
      for (const Eigen::Vector3d& e : {a, Eigen::Vector3d(-a), b, Eigen::Vector3d(-b)}) {
        const Eigen::Vector3d d = (f + step * e).normalized();
        int tip;
        const double sc = RingProtrusion(S, d, &tip);
        if (sc > best_score + 1e-9) {
          best_score = sc;
          f = d;
          improved = true;
        }
      }
    }
  }
  if (best_score < 4.0) {
    throw InvalidInput("no nose-like protrusion found (ring fall " + std::to_string(best_score) +
                       " mm), EstimateFaceFrame; pass a face scan, or check --units");
  }
  frame.protrusion_mm = best_score;
  int tip_sample;
  RingProtrusion(S, f, &tip_sample);
  FinishFrame(mesh, P, S, f, S.row(tip_sample).transpose(), 30.0, 2, &frame);
  return frame;
}

FaceFrame RefineFaceFrameAt(const Mesh& mesh, const FaceFrame& rough,
                            const Eigen::Vector3d& tip_mesh, const FaceFrameOptions& options) {
  if (!options.Check() || !(rough.mm_per_unit > 0.0) || !tip_mesh.allFinite() ||
      mesh.num_faces() == 0) {
    throw InvalidInput(
        "invalid face frame or tip, RefineFaceFrameAt; pass a frame from EstimateFaceFrame "
        "and a finite tip in mesh units, on a mesh with faces");
  }
  FaceFrame frame = rough;
  const double s = frame.mm_per_unit;
  const RowMatrixX3d P = mesh.V * s;
  const std::vector<int> sample_ids = SampleVertices(mesh, options.num_samples);
  RowMatrixX3d S(sample_ids.size(), 3);
  for (size_t i = 0; i < sample_ids.size(); ++i) S.row(i) = P.row(sample_ids[i]);
  // The tip is known: it snaps within 8 mm only (a cap that beat the nose may stand further
  // forward within the usual 30 mm).
  FinishFrame(mesh, P, S, rough.forward, tip_mesh * s, 8.0, 5, &frame);
  return frame;
}

namespace {

// The faces' samples in front of the tip within 85 mm: the region the symmetry plane is fitted on.
std::vector<int> FaceRegion(const RowMatrixX3d& S, const Eigen::Vector3d& t, const Eigen::Vector3d& fw) {
  std::vector<int> region;
  for (int i = 0; i < S.rows(); ++i) {
    const Eigen::Vector3d d = S.row(i).transpose() - t;
    if (d.norm() < 85.0 && d.dot(fw) > -45.0) region.push_back(i);
  }
  return region;
}

// Refines a symmetry plane on the samples `reg`: midpoints of mirror pairs (found in `grid`
// over `grid_pts`) lie on the plane; then a pattern search of the mirror score. Returns the
// score and the plane.
std::pair<double, Plane> RefinePlane(const RowMatrixX3d& S, Plane pl, const std::vector<int>& reg,
                                     double ang0, const PointGrid& grid, const RowMatrixX3d& grid_pts) {
  // Midpoints of mirror pairs lie on the plane.
  for (int it = 0; it < 10; ++it) {
    std::vector<Eigen::Vector3d> mids;
    std::vector<double> dists;
    for (int i : reg) {
      const Eigen::Vector3d q = S.row(i).transpose();
      double d;
      const int m = grid.Nearest(Reflect(q, pl), 8.0, &d);
      if (m < 0) continue;
      mids.push_back(0.5 * (q + grid_pts.row(m).transpose()));
      dists.push_back(d);
    }
    if (mids.size() < 50) break;
    std::vector<double> sorted = dists;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double cut = std::max(1.0, 2.5 * sorted[sorted.size() / 2]);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    int cnt = 0;
    for (size_t i = 0; i < mids.size(); ++i)
      if (dists[i] <= cut) c += mids[i], ++cnt;
    c /= cnt;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < mids.size(); ++i)
      if (dists[i] <= cut) cov += (mids[i] - c) * (mids[i] - c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    Eigen::Vector3d n = es.eigenvectors().col(0);
    if (n.dot(pl.n) < 0) n = -n;
    const double change = (n - pl.n).norm() + std::abs((c - pl.p).dot(n));
    pl = Plane{c, n};
    if (change < 1e-4) break;
  }
  // Then a pattern search of the mirror score itself (the midpoint update converges slowly
  // and stalls when the region is not centred): two rotations and the offset.
  double cur = MirrorScore(S, reg, grid, pl, 6.0);
  double ang = ang0 * M_PI / 180.0, off = 0.5 * ang0;
  for (int round = 0; round < 5; ++round) {
    bool improved = true;
    int guard = 0;
    while (improved && guard++ < 12) {
      improved = false;
      Eigen::Vector3d e1, e2;
      Perpendiculars(pl.n, &e1, &e2);
      const Plane tries[6] = {
          {pl.p, (pl.n + ang * e1).normalized()}, {pl.p, (pl.n - ang * e1).normalized()},
          {pl.p, (pl.n + ang * e2).normalized()}, {pl.p, (pl.n - ang * e2).normalized()},
          {pl.p + off * pl.n, pl.n},              {pl.p - off * pl.n, pl.n}};
      for (const Plane& t : tries) {
        const double sc = MirrorScore(S, reg, grid, t, 6.0);
        if (sc < cur - 1e-6) {
          cur = sc;
          pl = t;
          improved = true;
        }
      }
    }
    ang *= 0.5;
    off *= 0.5;
  }
  return std::make_pair(cur, pl);
}

// The symmetry plane of the face around the tip: a coarse search over planes through the
// region's centroid (the tip sample may sit a few mm off the midline on a round nose; the
// centroid of the nearly symmetric region does not), angle about f and a tilt toward f (the
// protrusion direction may be ~10 degrees off); the best few distinct normals refined (a face
// can be nearly symmetric about a transverse plane too at this coarse level); then the region
// re-centred on the plane (a region cut around an off-midline tip is lopsided) and refined
// once more. Writes symmetry_rms_mm.
Plane SymmetryPlane(const RowMatrixX3d& P, const RowMatrixX3d& S, const PointGrid& grid,
                    const Eigen::Vector3d& f, const Eigen::Vector3d& tip, FaceFrame* frame) {
  // The coarse searches score mirror distances against the samples only (fast; their ~2 mm
  // spacing is a constant floor that does not move the minimum).
  PointGrid sample_grid(S, 4.0);
  std::vector<int> region = FaceRegion(S, tip, f);
  Eigen::Vector3d a, b;
  Perpendiculars(f, &a, &b);
  std::vector<int> coarse;
  for (size_t i = 0; i < region.size(); i += std::max<size_t>(1, region.size() / 800))
    coarse.push_back(region[i]);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i : region) centroid += S.row(i).transpose();
  centroid /= std::max<size_t>(1, region.size());
  std::vector<std::pair<double, Plane>> cands;
  for (int k = 0; k < 36; ++k) {
    const double th = M_PI * k / 36.0;
    for (double tilt : {-0.3, -0.15, 0.0, 0.15, 0.3}) {
      const Plane pl{centroid, (std::cos(th) * a + std::sin(th) * b + tilt * f).normalized()};
      cands.emplace_back(MirrorScore(S, coarse, sample_grid, pl, 10.0), pl);
    }
  }
  std::sort(cands.begin(), cands.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<Plane> seeds;
  for (const auto& c : cands) {
    bool distinct = true;
    for (const auto& sd : seeds) distinct &= std::abs(sd.n.dot(c.second.n)) < std::cos(0.35);
    if (distinct) seeds.push_back(c.second);
    if (seeds.size() == 3) break;
  }
  std::vector<int> coarse_region;
  for (size_t i = 0; i < region.size(); i += std::max<size_t>(1, region.size() / 400))
    coarse_region.push_back(region[i]);
  double best_sc = std::numeric_limits<double>::infinity();
  Plane pl = seeds.front();
  for (const Plane& sd : seeds) {
    const auto r = RefinePlane(S, sd, coarse_region, 2.0, sample_grid, S);
    if (r.first < best_sc) best_sc = r.first, pl = r.second;
  }
  const Eigen::Vector3d t = tip - (tip - pl.p).dot(pl.n) * pl.n;
  const Eigen::Vector3d fw = (f - f.dot(pl.n) * pl.n).normalized();
  region = FaceRegion(S, t, fw);
  std::vector<int> sub;
  for (size_t i = 0; i < region.size(); i += std::max<size_t>(1, region.size() / 900))
    sub.push_back(region[i]);
  pl = RefinePlane(S, pl, sub, 0.5, grid, P).second;
  frame->symmetry_rms_mm = MirrorScore(S, sub, grid, pl, 10.0);
  return pl;
}

// The most protruding point along `fw` within `radius` of `tip` and 4 mm of the plane.
Eigen::Vector3d SnapTip(const RowMatrixX3d& P, const PointGrid& grid, const Plane& pl,
                        const Eigen::Vector3d& tip, const Eigen::Vector3d& fw, double radius) {
  std::vector<int> nb;
  grid.Radius(tip, radius, &nb);
  double best = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d t = tip;
  for (int i : nb) {
    const Eigen::Vector3d q = P.row(i).transpose();
    if (std::abs((q - pl.p).dot(pl.n)) > 4.0) continue;
    if (q.dot(fw) > best) best = q.dot(fw), t = q;
  }
  return t;
}

// The deepest concavity of the mid-sagittal section's front envelope within 28 mm above
// (`plus`, along u0) and below (`minus`) the tip.
void SectionConcavities(const Mesh& mesh, const RowMatrixX3d& P, const Eigen::Vector3d& t,
                        const Eigen::Vector3d& f, const Eigen::Vector3d& u0, double* plus, double* minus) {
  FaceFrame tmp;
  tmp.mm_per_unit = 1.0;
  tmp.origin = t;
  tmp.forward = f;
  tmp.up = u0;
  tmp.left = u0.cross(f);
  RowMatrixX3d H(P.rows(), 3);
  for (int i = 0; i < P.rows(); ++i) H.row(i) = tmp.ToHead(P.row(i).transpose()).transpose();
  const auto pts = PlaneSection(H, mesh.F, 0, 0.0, 0.25, Eigen::Vector3d(-30, -60, -60),
                                Eigen::Vector3d(30, 60, 40));
  const Envelope e = MakeEnvelope(pts, 1, 2, -60.0, 60.0, 0.5);
  *plus = *minus = 0.0;
  for (double h = 5.0; h <= 28.0; h += 0.5) {
    const double cp = Concavity(e, h, 4.0), cm = Concavity(e, -h, 4.0);
    if (!std::isnan(cp)) *plus = std::min(*plus, cp);
    if (!std::isnan(cm)) *minus = std::min(*minus, cm);
  }
}

// (5) pitch: least-squares plane of the face around (not on) the nose, for `rounds` rounds;
// updates the forward and up directions and the tip.
void FitPitch(const RowMatrixX3d& P, const RowMatrixX3d& S, const PointGrid& grid, const Plane& pl,
              int rounds, double snap_radius_mm, Eigen::Vector3d* f_io, Eigen::Vector3d* up_io,
              Eigen::Vector3d* tip_io) {
  const Eigen::Vector3d n = pl.n;
  Eigen::Vector3d &f = *f_io, &up = *up_io, &tip = *tip_io;
  const int pitch_rounds = rounds;
  for (int it = 0; it < pitch_rounds; ++it) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < S.rows(); ++i) {
      const Eigen::Vector3d d = S.row(i).transpose() - tip;
      const double x = d.dot(n), y = d.dot(up), z = d.dot(f);
      if (std::abs(x) > 55.0 || y > 70.0 || y < -75.0 || z < -50.0) continue;
      if (std::sqrt(x * x + y * y) < 28.0) continue;
      pts.push_back(d);
      c += d;
    }
    if (pts.size() < 30) break;
    c /= pts.size();
    // Only the pitch is fitted: the plane z = alpha * y + beta in the sagittal (up, f) plane.
    double syy = 0, syz = 0;
    for (const auto& d : pts) {
      const double y = (d - c).dot(up), z = (d - c).dot(f);
      syy += y * y;
      syz += y * z;
    }
    const double alpha = syz / syy;  // dz/dy of the face plane
    // Face plane normal in (up, f): (-alpha, 1) normalized.
    const Eigen::Vector3d fn = (f - alpha * up).normalized();
    f = fn;
    up = n.cross(f).dot(up) > 0 ? n.cross(f) : Eigen::Vector3d(-n.cross(f));
    up.normalize();
    tip = SnapTip(P, grid, pl, tip, f, snap_radius_mm);
  }
}

// The tip is a vertex, up to a mesh edge off the nose's crest, and the head frame's x = 0
// passes through the origin (the profiles of nasion, subnasale, lips and chin are cut there):
// the origin moves sideways, along n only, to the apex of the quadric z(x, y) fitted to the
// surface within 9 mm of the tip (not onto the symmetry plane, whose offset is a mirror-score
// optimum). The radius is measured in docs/method/landmarks-cues.md.
Eigen::Vector3d CentreOnNoseCrest(const RowMatrixX3d& P, const PointGrid& grid, const Eigen::Vector3d& n,
                                  const Eigen::Vector3d& f, Eigen::Vector3d tip) {
  const Eigen::Vector3d u = f.cross(n);
  std::vector<int> near;
  grid.Radius(tip, 9.0, &near);
  if (near.size() >= 12) {
    Eigen::MatrixXd A(near.size(), 6);
    Eigen::VectorXd z(near.size());
    for (size_t k = 0; k < near.size(); ++k) {
      const Eigen::Vector3d d = P.row(near[k]).transpose() - tip;
      const double x = d.dot(n), y = d.dot(u);
      A.row(k) << 1.0, x, y, x * x, x * y, y * y;
      z(k) = d.dot(f);
    }
    const Eigen::VectorXd c = A.colPivHouseholderQr().solve(z);
    Eigen::Matrix2d hess;
    hess << 2 * c(3), c(4), c(4), 2 * c(5);
    if (c.allFinite() && hess(0, 0) < 0 && hess.determinant() > 0) {
      const Eigen::Vector2d apex = hess.inverse() * Eigen::Vector2d(-c(1), -c(2));
      if (apex.norm() <= 3.0) tip += apex.x() * n;
    }
  }
  return tip;
}

// Steps (3)-(5) from a forward direction `f` and a tip (mm, mesh axes): the symmetry plane,
// the up sign and the pitch; writes the axes, the origin and symmetry_rms_mm.
void FinishFrame(const Mesh& mesh, const RowMatrixX3d& P, const RowMatrixX3d& S,
                 Eigen::Vector3d f, Eigen::Vector3d tip, double snap_radius_mm,
                 int pitch_rounds, FaceFrame* out) {
  FaceFrame& frame = *out;
  const double s = frame.mm_per_unit;
  // (3) symmetry plane: region = front of the face around the tip.
  PointGrid grid(P, 2.0);
  const Plane pl = SymmetryPlane(P, S, grid, f, tip, &frame);
  // Forward into the plane; tip onto the plane's most protruding point.
  const Eigen::Vector3d n = pl.n;
  f = (f - f.dot(n) * n).normalized();
  tip = SnapTip(P, grid, pl, tip, f, snap_radius_mm);
  // (4) up sign from the concave corner below the nose (the subnasale): on the mid-sagittal
  // section's front envelope, the strongest groove within 28 mm of the tip is below it.
  const Eigen::Vector3d u0 = f.cross(n);
  double c_plus, c_minus;
  SectionConcavities(mesh, P, tip, f, u0, &c_plus, &c_minus);
  Eigen::Vector3d up = c_plus < c_minus ? Eigen::Vector3d(-u0) : u0;
  // (5) pitch (2 rounds from the frame's own tip, 5 about a given one).
  FitPitch(P, S, grid, pl, pitch_rounds, snap_radius_mm, &f, &up, &tip);
  frame.forward = f;
  frame.up = up;
  frame.left = up.cross(f).normalized();
  frame.origin = CentreOnNoseCrest(P, grid, n, f, tip) / s;
}

}  // namespace
}  // namespace facerig

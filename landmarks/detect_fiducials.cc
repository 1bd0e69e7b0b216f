#include "landmarks/detect_fiducials.h"

#include <algorithm>
#include <array>
#include <initializer_list>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <optional>
#include <queue>
#include <tuple>

#include "core/adjacency.h"
#include "core/errors.h"
#include "core/landmark_names.h"
#include "core/topology.h"
#include "landmarks/colour_cues.h"
#include "landmarks/curvature.h"
#include "landmarks/fiducials/envelope_search.h"

namespace facerig {
namespace {

using fiducials::ArgBest;
using fiducials::EnvelopeCrest;
using fiducials::MostMedialBend;
using fiducials::SectionBend;
using fiducials::WalkExtreme;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// An opening's corner standing this far (mm) behind the surface around it is recessed (a cut-out
// mouth: lips roll inward; up to 3.4 mm on slit mouths with puckered or sideways lips, 7+ on
// ICT-FaceKit's) or, for the eyes, kEyeRecessMm (lids are thin; ICT's eye holes 3.6+).
constexpr double kMouthRecessMm = 4.5, kEyeRecessMm = 3.0;
// An eye opening is the eye only within this distance (mm, in the face plane) of the mean of
// dlib's six eye-contour points.
constexpr double kEyeOpeningFromDlibMm = 10.0;
// A patch off the skin's colour is the eye only within this distance (mm, face plane) of
// dlib's eye centre (a scan's shading makes patches on the cheek below).
constexpr double kScleraFromDlibMm = 15.0;
// An eye-corner pair whose midpoint lies this close (mm, face plane) to dlib's eye centre is
// kept when its corners disagree with dlib's.
constexpr double kEyePairFromDlibMm = 4.0;
// The red lips reaching this far (mm) past both ends of the mouth opening bound the corners.
constexpr double kLipsBeyondOpeningMm = 3.0;

struct Candidate {
  Eigen::Vector3d head = Eigen::Vector3d::Zero();  // head frame, mm
  double confidence = 0.0;
  std::string cue;
};

class FiducialFinder {
 public:
  using Priors = std::array<std::optional<Eigen::Vector3d>, 68>;
  /// `priors`: the image cue's 68 points in the head frame (may be null), used as search
  /// windows where the geometry is ambiguous.
  FiducialFinder(const Mesh& mesh, const FaceFrame& frame, const DetectLandmarksOptions& opt,
                 std::vector<std::string>* notes, const Priors* priors)
      : mesh_(mesh), frame_(frame), opt_(opt), notes_(notes), priors_(priors) {
    H_ = ToHeadFrame(mesh, frame);
    grid_ = std::make_unique<PointGrid>(H_, 3.0);
  }

  std::map<std::string, Candidate> Run() {
    Profile();
    Loops();
    MouthFromLoopOrProfile();
    Alare();
    Eyes();
    Checks();
    return found_;
  }

  const RowMatrixX3d& head() const { return H_; }

  // The visible mouth corners of a recessed (cut-out) mouth: the lateral ends of the lip slit
  // seen from the front. A frontal depth map (head frame, orthographic, 0.25 mm cells, the
  // front-most surface) of the mouth region; a cell is in the slit where the surface there
  // lies `kDrop` mm or more behind the surface within `kWin` mm both above and below it (the
  // groove between the lips) or where no surface is seen (the opening itself). The slit is
  // the connected set of such cells that crosses the mouth opening's centre line; its
  // leftmost and rightmost cells are the corners (on the surface there). nullopt without a
  // mouth opening.
  const std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& MouthSlitCorners() {
    if (!slit_done_) {
      slit_ = ComputeMouthSlitCorners();
      slit_done_ = true;
    }
    return slit_;
  }

  // How far (mm) the surface within 4 mm sideways of `c` (head frame) stands in front of it:
  // a corner on an opening's boundary that lies well behind the surface around it is not the
  // visible corner (a cut-out mouth or eye socket, whose lips or lids roll inward).
  double RecessMm(const Eigen::Vector3d& c) const {
    std::vector<int> nb;
    grid_->Radius(c, 9.0, &nb);
    double front = 0.0;
    for (int i : nb)
      if ((H_.row(i).head<2>().transpose() - c.head<2>()).norm() < 4.0)
        front = std::max(front, H_(i, 2) - c.z());
    return front;
  }

 private:
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> ComputeMouthSlitCorners() {
    if (!mouth_loop_) return std::nullopt;
    constexpr double kDrop = 0.5, kWin = 5.0;
    constexpr double kRes = 0.25;
    const LoopInfo& L = *mouth_loop_;
    const double x0 = L.lo.x() - 15.0, x1 = L.hi.x() + 15.0;
    const double y0 = L.lo.y() - kWin - 4.0, y1 = L.hi.y() + kWin + 4.0;
    const int nx = static_cast<int>((x1 - x0) / kRes) + 1, ny = static_cast<int>((y1 - y0) / kRes) + 1;
    const double z_floor = L.lo.z() - 30.0;  // ignore the back of a head seen through the mouth
    std::vector<double> z(static_cast<size_t>(nx) * ny, kNaN);
    for (int f = 0; f < mesh_.num_faces(); ++f) {
      const Eigen::Vector3d a = H_.row(mesh_.F(f, 0)).transpose(),
                            b = H_.row(mesh_.F(f, 1)).transpose(),
                            c = H_.row(mesh_.F(f, 2)).transpose();
      const double bx0 = std::min({a.x(), b.x(), c.x()}), bx1 = std::max({a.x(), b.x(), c.x()});
      const double by0 = std::min({a.y(), b.y(), c.y()}), by1 = std::max({a.y(), b.y(), c.y()});
      if (bx1 < x0 || bx0 > x1 || by1 < y0 || by0 > y1) continue;
      if (std::max({a.z(), b.z(), c.z()}) < z_floor) continue;
      const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
      if (std::abs(det) < 1e-12) continue;
      const int i0 = std::max(0, static_cast<int>(std::ceil((bx0 - x0) / kRes))),
                i1 = std::min(nx - 1, static_cast<int>(std::floor((bx1 - x0) / kRes)));
      const int j0 = std::max(0, static_cast<int>(std::ceil((by0 - y0) / kRes))),
                j1 = std::min(ny - 1, static_cast<int>(std::floor((by1 - y0) / kRes)));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double px = x0 + i * kRes, py = y0 + j * kRes;
          const double u = ((px - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (py - a.y())) / det;
          const double v = ((b.x() - a.x()) * (py - a.y()) - (px - a.x()) * (b.y() - a.y())) / det;
          if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
          const double pz = a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z());
          double& cell = z[static_cast<size_t>(j) * nx + i];
          if (std::isnan(cell) || pz > cell) cell = pz;
        }
    }
    auto at = [&](int i, int j) { return z[static_cast<size_t>(j) * nx + i]; };
    const int w = static_cast<int>(std::lround(kWin / kRes));
    std::vector<double> drop(z.size(), kNaN);  // +inf where no surface is seen
    std::vector<double> rim(z.size(), kNaN);   // the lower of the surfaces above and below
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double zc = at(i, j);
        double up = kNaN, down = kNaN;
        for (int d = 1; d <= w; ++d) {
          if (j + d < ny && !std::isnan(at(i, j + d)) && !(at(i, j + d) <= up)) up = at(i, j + d);
          if (j - d >= 0 && !std::isnan(at(i, j - d)) && !(at(i, j - d) <= down)) down = at(i, j - d);
        }
        const size_t k = static_cast<size_t>(j) * nx + i;
        if (!std::isnan(up) && !std::isnan(down)) rim[k] = std::min(up, down);
        if (std::isnan(zc)) {
          drop[k] = std::numeric_limits<double>::infinity();
        } else if (!std::isnan(rim[k])) {
          drop[k] = rim[k] - zc;
        }
      }
    // Seed: the groove cell on the opening's centre column nearest the opening's centre. Lips
    // pressed together (the lower lip pushed up) leave only a shallow crease: then the deepest
    // cell of the column within the opening's height (+-5 mm), at least kMinDrop deep, and the
    // slit is followed down to 0.6 of its depth.
    const int ic = std::clamp(static_cast<int>(std::lround((L.c.x() - x0) / kRes)), 0, nx - 1);
    const int jc = std::clamp(static_cast<int>(std::lround((L.c.y() - y0) / kRes)), 0, ny - 1);
    auto drop_at = [&](int i, int j) { return drop[static_cast<size_t>(j) * nx + i]; };
    double thr = kDrop;
    int js = -1;
    for (int d = 0; d < ny && js < 0; ++d)
      for (int j : {jc - d, jc + d})
        if (j >= 0 && j < ny && drop_at(ic, j) >= kDrop) {
          js = j;
          break;
        }
    if (js < 0) {
      constexpr double kMinDrop = 0.15;
      double best = kMinDrop;
      for (int j = std::max(0, static_cast<int>((L.lo.y() - 5.0 - y0) / kRes));
           j < std::min(ny, static_cast<int>((L.hi.y() + 5.0 - y0) / kRes)); ++j)
        if (drop_at(ic, j) >= best) best = drop_at(ic, j), js = j;
      thr = 0.6 * best;
    }
    std::vector<char> slit(z.size(), 0);
    for (size_t k = 0; k < z.size(); ++k) slit[k] = drop[k] >= thr;
    if (js < 0) {
      Note("mouth slit: no lip groove on the mouth's centre line");
      return std::nullopt;
    }
    std::vector<char> seen(z.size(), 0);
    std::queue<std::pair<int, int>> q;
    seen[static_cast<size_t>(js) * nx + ic] = 1;
    q.push({ic, js});
    int il = -1, jl = -1, ir = nx, jr = -1;
    bool touches_border = false;
    while (!q.empty()) {
      const auto [i, j] = q.front();
      q.pop();
      if (i > il) il = i, jl = j;
      if (i < ir) ir = i, jr = j;
      if (i == 0 || i == nx - 1) touches_border = true;
      for (auto [di, dj] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int a = i + di, b = j + dj;
        if (a < 0 || a >= nx || b < 0 || b >= ny) continue;
        const size_t k = static_cast<size_t>(b) * nx + a;
        if (slit[k] && !seen[k]) seen[k] = 1, q.push({a, b});
      }
    }
    if (touches_border) {
      Note("mouth slit: the slit reaches the edge of the mouth region (no corner)");
      return std::nullopt;
    }
    auto point = [&](int i, int j) {
      // On the surface at the corner: the lips' front (the rim of the groove) where both lips
      // are seen, else the groove's floor.
      const double r = rim[static_cast<size_t>(j) * nx + i];
      const double zz = !std::isnan(r) ? r : at(i, j);
      return Eigen::Vector3d(x0 + i * kRes, y0 + j * kRes, std::isnan(zz) ? L.lo.z() : zz);
    };
    return std::make_pair(point(il, jl), point(ir, jr));
  }

 public:
  const PointGrid& grid() const { return *grid_; }

  // A brow point from the brow ridge (see DetectLandmarks): `p` the image cue's brow point,
  // `eye0` the first of that eye's six contour points among `priors` (head frame).
  std::optional<Eigen::Vector3d> BrowFromRidge(const Eigen::Vector3d& p, const Priors& priors,
                                               int eye0) {
    double ey = 0.0;
    int ne = 0;
    for (int e = eye0; e < eye0 + 6; ++e)
      if (priors[e]) ey += priors[e]->y(), ++ne;
    if (ne < 4) return std::nullopt;
    ey /= ne;
    const double x = p.x(), lo = ey + 3.0, hi = ey + 40.0;
    // PlaneSection cuts only triangles with a vertex in the box: the box reaches a few mm past
    // the plane (a box 1 mm either side skipped ICT-FaceKit's 2-4 mm brow triangles that no
    // vertex of held within it, left gaps, and a third of its inner-brow sections found no
    // bend: dlib's point 21 stayed 9 mm low there).
    const Envelope env =
        MakeEnvelope(PlaneSection(H_, mesh_.F, 0, x, 0.25, Eigen::Vector3d(x - 6, lo - 8, -100),
                                  Eigen::Vector3d(x + 6, hi + 8, 100)),
                     1, 2, lo, hi, 0.5);
    int ia = 0, ib = env.size() - 1;
    while (ia < env.size() && std::isnan(env.z[ia])) ++ia;
    while (ib >= 0 && std::isnan(env.z[ib])) --ib;
    if (ib - ia < 20) return std::nullopt;  // under 10 mm of section
    const double za = env.z[ia], zb = env.z[ib], ta = env.param(ia), tb = env.param(ib);
    std::optional<double> crest;
    double best = -std::numeric_limits<double>::infinity();
    for (int i = ia; i <= ib; ++i) {
      if (std::isnan(env.z[i])) continue;
      const double t = env.param(i), h = env.z[i] - (za + (zb - za) * (t - ta) / (tb - ta));
      if (h > best) best = h, crest = t;
    }
    if (!crest) return std::nullopt;
    std::optional<double> top;
    double most = std::numeric_limits<double>::infinity();
    for (double t = *crest + 1.0; t <= *crest + 20.0; t += env.bin) {
      const double c = Concavity(env, t, 4.0);
      if (!std::isnan(c) && c < most) most = c, top = t;
    }
    if (!top) return std::nullopt;
    // The nearest sampled bin to the half-way height.
    const int i0 = env.index(0.5 * (*crest + *top));
    for (int d = 0; d < 10; ++d)
      for (int i : {i0 - d, i0 + d})
        if (i >= 0 && i < env.size() && !std::isnan(env.z[i])) return env.p[i];
    return std::nullopt;
  }

  // Onto the surface: where the line through `p` (head frame) along the forward axis meets the
  // mesh nearest to p (within 8 mm of it); else the nearest vertex (p itself if none is near).
  Eigen::Vector3d SnapToSurface(const Eigen::Vector3d& p) {
    if (vf_.empty()) {
      vf_.resize(mesh_.num_vertices());
      for (int f = 0; f < mesh_.num_faces(); ++f)
        for (int k = 0; k < 3; ++k) vf_[mesh_.F(f, k)].push_back(f);
    }
    std::vector<int> nb;
    grid_->Radius(p, 8.0, &nb);
    std::vector<int> faces;
    for (int v : nb) faces.insert(faces.end(), vf_[v].begin(), vf_[v].end());
    std::sort(faces.begin(), faces.end());
    faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
    double best = 8.0;
    std::optional<Eigen::Vector3d> hit;
    for (int f : faces) {
      const Eigen::Vector3d a = H_.row(mesh_.F(f, 0)).transpose(),
                            b = H_.row(mesh_.F(f, 1)).transpose(),
                            c = H_.row(mesh_.F(f, 2)).transpose();
      const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
      if (std::abs(det) < 1e-12) continue;
      const double u = ((p.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (p.y() - a.y())) / det;
      const double v = ((b.x() - a.x()) * (p.y() - a.y()) - (p.x() - a.x()) * (b.y() - a.y())) / det;
      if (u < 0 || v < 0 || u + v > 1) continue;
      const double z = a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z());
      if (std::abs(z - p.z()) < best) {
        best = std::abs(z - p.z());
        hit = Eigen::Vector3d(p.x(), p.y(), z);
      }
    }
    if (hit) return *hit;
    const int v = grid_->Nearest(p, 20.0);
    return v >= 0 ? Eigen::Vector3d(H_.row(v).transpose()) : p;
  }

 private:
  void Note(const std::string& s) {
    if (notes_) notes_->push_back(s);
  }
  void Set(std::string_view name, const Eigen::Vector3d& head, double conf,
           const std::string& cue) {
    found_[std::string(name)] = Candidate{head, conf, cue};
  }
  bool Has(std::string_view name) const { return found_.count(std::string(name)) > 0; }
  Eigen::Vector3d Get(std::string_view name) const { return found_.at(std::string(name)).head; }

  Envelope MidProfile(double x) {
    const Eigen::Vector3d lo(-40, -160, -120), hi(40, 160, 60);
    const auto pts = PlaneSection(H_, mesh_.F, 0, x, 0.25, lo, hi);
    return MakeEnvelope(pts, 1, 2, -150.0, 150.0, 0.5);
  }

  void Profile() {
    prof_ = MidProfile(0.0);
    // Pronasale: the most protruding point of the midline profile near the most protruding
    // vertex by the frame origin, taken at the vertex nearest it. The most protruding vertex
    // alone can sit a column off the midline. The profile's point itself lies between the
    // vertices, and ICT-FaceKit's Multi-PIE tip is a vertex, so the vertex nearest the
    // profile's point is taken (docs/method/landmarks-cues.md, "Measurements behind the rules").
    std::vector<int> nb;
    grid_->Radius(Eigen::Vector3d::Zero(), 20.0, &nb);
    int best = -1;
    for (int i : nb) {
      if (std::abs(H_(i, 0)) > 5.0) continue;
      if (best < 0 || H_(i, 2) > H_(best, 2)) best = i;
    }
    if (best < 0) {
      Note("pronasale: no vertex near the nose tip estimate");
      return;
    }
    Eigen::Vector3d prn = H_.row(best).transpose();
    if (const auto t = ArgBest(prof_, prn.y() - 5.0, prn.y() + 5.0, true,
                               [&](double t) { return prof_.at(t); })) {
      const Eigen::Vector3d q = prof_.p[prof_.index(*t)];
      const int v = grid_->Nearest(q, 5.0);
      prn = v >= 0 ? Eigen::Vector3d(H_.row(v).transpose()) : q;
    }
    Set(kPronasale, prn, 0.9, "curvature");
    const double yp = prn.y();
    // Subnasale: the concave corner under the nose.
    auto sn = ArgBest(prof_, yp - 30.0, yp - 3.0, false,
                      [&](double t) { return Concavity(prof_, t, 4.0); });
    if (sn && Concavity(prof_, *sn, 4.0) < -0.8) {
      Set(kSubnasale, prof_.p[prof_.index(*sn)], 0.8, "curvature");
    } else {
      Note("subnasale: no concave corner under the nose");
    }
    // Nasion: the deepest point of the profile between the nose and the brow: walking up
    // from the nose, the running minimum once the profile has risen 1 mm above it again.
    // A receding forehead (or a face pitched back a little) never rises that far: there the
    // nasion is the profile's sharpest concave bend 15..60 mm above the tip (identity 4
    // puckered rises 0.8 mm; the running minimum went on to the hairline, 95 mm).
    std::optional<double> na;
    double run = std::numeric_limits<double>::infinity();
    bool rose = false;
    for (double t = yp + 8.0; t <= yp + 85.0; t += prof_.bin) {
      const double z = prof_.at(t);
      if (std::isnan(z)) continue;
      if (z < run) {
        run = z;
        na = t;
      } else if (z > run + 1.0) {
        rose = true;
        break;
      }
    }
    if (!rose) {
      na = ArgBest(prof_, yp + 15.0, yp + 60.0, false,
                   [&](double t) { return Concavity(prof_, t, 6.0); });
      if (na && !(Concavity(prof_, *na, 6.0) < -0.5)) na.reset();
    }
    if (na && prof_.at(*na) < prn.z() - 8.0) {
      Set(kNasion, prof_.p[prof_.index(*na)], 0.8, "curvature");
    } else {
      Note("nasion: no depression between nose and brow");
    }
  }

  void Loops() {
    const auto loops = BoundaryLoops(mesh_);
    for (const auto& loop : loops) {
      if (loop.size() < 6) continue;
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
      for (int v : loop) {
        const Eigen::Vector3d p = H_.row(v).transpose();
        c += p;
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      c /= loop.size();
      const Eigen::Vector3d ext = hi - lo;
      if (ext.x() > 120.0 || ext.y() > 80.0) continue;  // the outer border, not a feature
      LoopInfo info{loop, c, lo, hi};
      // The mouth: a wide opening below the nose tip (not relative to the profile's
      // subnasale, which full lips can pull down to the lip contact). With the image cue,
      // the opening nearest dlib's mouth centre, within 15 mm of it.
      const double yp = Has(kPronasale) ? Get(kPronasale).y() : 0.0;
      if (std::abs(c.x()) < 20.0 && c.y() < yp - 8.0 && c.y() > yp - 75.0 && ext.x() > 20.0 &&
          ext.x() < 90.0 && ext.y() < 60.0) {
        const auto mc = PriorMean({48, 54, 62, 66});
        auto score = [&](const LoopInfo& l) {
          return mc ? (l.c - *mc).head<2>().norm() : std::abs(l.c.x());
        };
        if (mc && score(info) > 15.0) {
          Note("mouth: an opening 15+ mm from the image cue's mouth skipped");
        } else if (!mouth_loop_ || score(info) < score(*mouth_loop_)) {
          mouth_loop_ = info;
        }
      } else if (std::abs(c.x()) > 12.0 && std::abs(c.x()) < 60.0 && c.y() > -5.0 &&
                 c.y() < 60.0 && ext.x() > 12.0 && ext.x() < 50.0 && ext.y() < 30.0) {
        // With the image cue, only an opening around dlib's eye: a scan's holes under the
        // brow or beside the nose are not the fissure.
        const auto eye = c.x() > 0 ? PriorMean({42, 43, 44, 45, 46, 47})
                                   : PriorMean({36, 37, 38, 39, 40, 41});
        if (eye && (c - *eye).head<2>().norm() > kEyeOpeningFromDlibMm) {
          Note("eye corners: an opening " + std::to_string((c - *eye).head<2>().norm()) +
               " mm from the image cue's eye skipped");
          continue;
        }
        auto& slot = c.x() > 0 ? eye_loop_l_ : eye_loop_r_;
        if (!slot || ext.x() > slot->hi.x() - slot->lo.x()) slot = info;
      }
    }
  }

  struct LoopInfo {
    std::vector<int> loop;
    Eigen::Vector3d c, lo, hi;
  };

  void MouthFromLoopOrProfile() {
    if (!Has(kPronasale)) return;
    const double yp = Get(kPronasale).y();
    double y_st_up = kNaN, y_st_low = kNaN;
    double x_mid = 0.0, x_low = 0.0;
    bool shifted = false;
    // Lips whose middle slid further sideways than their corners' midpoint (`x_corners`).
    bool outward = false;
    double x_corners = 0.0;
    if (mouth_loop_) {
      const auto& L = mouth_loop_->loop;
      int il = -1, ir = -1;
      for (int v : L) {
        const Eigen::Vector3d p = H_.row(v).transpose();
        if (il < 0 || p.x() > H_(il, 0)) il = v;
        if (ir < 0 || p.x() < H_(ir, 0)) ir = v;
      }
      Set(kCheilionL, H_.row(il).transpose(), 0.85, "boundary");
      Set(kCheilionR, H_.row(ir).transpose(), 0.85, "boundary");
      // The lips' own midline: an expression can shift the mouth sideways, and the labrale
      // and stomion travel with it.
      // A recessed opening's corners lie behind the visible ones: the lip slit's ends then.
      Eigen::Vector3d cl = H_.row(il).transpose(), cr = H_.row(ir).transpose();
      if (std::max(RecessMm(cl), RecessMm(cr)) > kMouthRecessMm)
        if (const auto& sc = MouthSlitCorners()) cl = sc->first, cr = sc->second;
      const double xl = cl.x(), xr = cr.x();
      x_mid = 0.5 * (xl + xr);
      // One corner pulled in to under half the other's distance from the face's midline: the
      // whole mouth has moved sideways (not one corner out, as in a one-sided smile).
      shifted = std::min(std::abs(xl), std::abs(xr)) < 0.5 * std::max(std::abs(xl), std::abs(xr));
      const double slope = shifted ? (cl.z() - cr.z()) / (xl - xr) : 0.0;
      x_corners = x_mid;
      // The lower lip's own arc: the jaw carries it sideways without the upper lip (ICT
      // jawLeft: lower lip 7.9 mm, upper 1.7, chin 8.6). A chin off the face's midline (the
      // crest of its section 18 mm under the opening, 5+ mm toward the corners' midpoint)
      // means the jaw moved: the lower lip's midline is then its own arc's crest, not pulled
      // inward, as for a mouth moved sideways (the other ICT expressions' chins are within
      // 2.1 mm). Otherwise the upper lip's midline (the lower lip's own crest everywhere made
      // the synthetic labrale inferius worse).
      double y_low_edge = std::numeric_limits<double>::infinity();
      for (int v : L)
        if (std::abs(H_(v, 0) - x_mid) < 3.0) y_low_edge = std::min(y_low_edge, H_(v, 1));
      const double chin = std::isfinite(y_low_edge) ? ChinCrest(y_low_edge - 18.0) : kNaN;
      const bool jaw_moved = std::abs(chin) > 5.0 && chin * x_mid > 0.0;
      x_low = jaw_moved ? LipCrest(L, x_mid, slope, true, -1) : kNaN;
      x_mid = LipCrest(L, x_mid, slope, shifted);
      if (!jaw_moved) x_low = x_mid;
      outward = x_mid != x_corners && (x_mid - x_corners) * x_corners > 0.0;
      int up = -1, low = -1;
      for (int v : L) {
        if (std::abs(H_(v, 0) - x_mid) <= 3.0 && (up < 0 || H_(v, 1) > H_(up, 1))) up = v;
        if (std::abs(H_(v, 0) - x_low) <= 3.0 && (low < 0 || H_(v, 1) < H_(low, 1))) low = v;
      }
      if (up >= 0) {
        // The exact midline point on the upper side: interpolate along the loop.
        Set(kStomion, MidlineOnLoop(L, up, x_mid), 0.85, "boundary");
        y_st_up = Get(kStomion).y();
        if (low < 0) {  // no opening under the lower lip's crest: the upper lip's midline
          x_low = x_mid;
          for (int v : L)
            if (std::abs(H_(v, 0) - x_low) <= 3.0 && (low < 0 || H_(v, 1) < H_(low, 1))) low = v;
        }
        y_st_low = MidlineOnLoop(L, low, x_low, false).y();
      }
    }
    const Envelope prof = std::abs(x_mid) > 1.0 ? MidProfile(x_mid) : prof_;
    const Envelope prof_low = x_low == x_mid ? prof : std::abs(x_low) > 1.0 ? MidProfile(x_low) : prof_;
    if (std::isnan(y_st_up)) {
      // Closed mouth without a slit: the lip contact is the deepest groove of the profile
      // between the nose and the chin; the image cue's stomion (dlib 62/66) narrows the
      // window where it exists, else it starts below the profile's subnasale corner.
      double lo = yp - 60.0, hi = (Has(kSubnasale) ? Get(kSubnasale).y() : yp - 10.0) - 6.0;
      if (const auto st = PriorMean({62, 66})) {
        lo = st->y() - 8.0;
        hi = std::min(st->y() + 8.0, yp - 12.0);
      }
      auto st = ArgBest(prof, lo, hi, false, [&](double t) { return Concavity(prof, t, 2.5); });
      if (st && Concavity(prof, *st, 2.5) < -0.4) {
        Set(kStomion, prof.p[prof.index(*st)], 0.6, "curvature");
        y_st_up = y_st_low = *st;
        x_low = x_mid;
      } else {
        Note("stomion: no mouth slit or lip groove");
        return;
      }
    }
    // The upper lip, walking up its profile from the stomion: the first peak is labrale
    // superius (the lip's most protruding point), the valley after it, on the nose's own
    // midline profile, is subnasale (the deepest point under the nose). Walking, not an
    // argmax over a window: a window that reaches the nose finds the columella instead.
    auto ls = WalkExtreme(prof, y_st_up + 0.5, yp - 3.0, true, 0.8);
    const auto ls0 =
        std::abs(x_mid) > 1.0 ? WalkExtreme(prof_, y_st_up + 0.5, yp - 3.0, true, 0.8) : ls;
    // Subnasale: the sharpest concave corner between the lip peak and the nose tip, where the
    // columella meets the lip (not the deepest point: a flat or receding upper lip has its
    // deepest point low on the lip; not the first valley: a philtrum bulge or the white roll
    // above the vermilion makes shallow valleys on the lip).
    // The corner is looked for within 0.5..1 mm (depth, see below) of the deepest point of that
    // stretch: up on the columella a rounded nose has sharper bends than its corner. (0.1 mm
    // would match the synthetic faces' subnasale, their profile's deepest point, but not
    // ICT-FaceKit's: a raised upper lip, e.g. mouthUpperUp, has its deepest point low on the
    // lip, 5 mm below Multi-PIE's point 33.)
    // A mouth whose lips' middle is off the face's midline (1+ mm) but not moved as a whole (see
    // below) pulls the columella's base with it, about 0.3 of the way (the synthetic faces'
    // mouth_left / right: lips' middle 4.7..7.8 mm, subnasale 1.2..2.3 mm): the corner is looked
    // for on the profile that far toward the lips' middle (full lips moved sideways, with no
    // valley on either profile, otherwise had the fallback's corner up on the columella).
    std::optional<double> sn;
    constexpr double kSnLipShare = 0.3;
    const bool sn_shift = !shifted && std::abs(x_mid) > 1.0;
    const Envelope prof_sn_own = sn_shift ? MidProfile(kSnLipShare * x_mid) : Envelope{};
    const Envelope& ps = sn_shift ? prof_sn_own : prof_;
    if (ls0) {
      const auto deep =
          ArgBest(ps, *ls0 + 1.0, yp - 3.0, false, [&](double t) { return ps.at(t); });
      // How far (depth) above the deepest point the corner may lie scales with the sharpest
      // bend of the stretch: 0.3 of its 3 mm concavity, 0.5..1 mm. A sharp junction
      // (ICT-FaceKit: -2.2 .. -6.2 mm) is the subnasale itself and lies up to 1 mm above a
      // flat lip's deepest point; a rounded one (the synthetic faces: -1.5 .. -2.9 mm) has its
      // subnasale at the valley's bottom, and its sharpest bends 0.7-0.8 mm higher, up the
      // columella, are a mesh row or two off. The floor and the share are measured in
      // docs/method/landmarks-cues.md.
      const auto sharp = ArgBest(ps, *ls0 + 2.0, yp - 3.0, false,
                                 [&](double t) { return Concavity(ps, t, 3.0); });
      const double tol = sharp ? std::clamp(-0.3 * Concavity(ps, *sharp, 3.0), 0.5, 1.0) : 1.0;
      const double z_max = deep ? ps.at(*deep) + tol : kNaN;
      sn = ArgBest(ps, *ls0 + 2.0, yp - 3.0, false, [&](double t) {
        return ps.at(t) <= z_max ? Concavity(ps, t, 3.0) : kNaN;
      });
      if (sn && !(Concavity(ps, *sn, 3.0) < -0.8)) sn.reset();
      if (sn) {
        // The 3 mm stencil's bend sits up on a rounded columella, above the corner: on
        // identity 8's smooth synthetic profile 1.0 mm above the deepest point and 0.5 mm above
        // the sharpest bend; on the 20k-vertex synthetic meshes (rows 1.4 mm apart) often one
        // row up (1.4-1.9 mm above the truth). A 1.5 mm stencil, searched from there down to
        // 2 mm lower, takes the corner's own bend (ICT-FaceKit's Multi-PIE point 33 lies above
        // the 3 mm bend, and no sharper bend lies below it there).
        const double s0 = *sn;
        const auto r = ArgBest(ps, s0 - 2.0, s0, false, [&](double t) {
          return ps.at(t) <= z_max ? Concavity(ps, t, 1.5) : kNaN;
        });
        if (r) sn = r;
      }
    }
    double sn_conf = 0.8, ls_conf = 0.75;
    if (!sn) {
      // No valley (a smile can flatten the upper lip into a slope up to the nose): the
      // sharpest concave corner between the lip and the nose tip.
      const double lo = (ls0 ? *ls0 : y_st_up) + 4.0;
      auto c = ArgBest(ps, lo, yp - 3.0, false, [&](double t) { return Concavity(ps, t, 4.0); });
      if (c && Concavity(ps, *c, 4.0) < -0.8) {
        sn = c;
        sn_conf = 0.6;
      }
    }
    if (sn) {
      // The subnasale lies at the columella's base, which a lip moved sideways as a whole
      // drags with it (ICT mouthLeft: 7 mm, the lips' middle 16 mm): then on the columella's
      // own crest, not the face's midline, toward the lips' middle and not past it. (Not for
      // a centred mouth: on the synthetic faces' rounder noses the crest, the front-most
      // point, slides 7 mm down the side of a nose tilted by the frame's small errors.)
      Eigen::Vector3d p_sn = ps.p[ps.index(*sn)];
      if (const auto xc = shifted ? ColumellaX(*sn, yp) : std::nullopt;
          xc && std::abs(*xc) > 1.0 && *xc * x_mid > 0.0 && std::abs(*xc) <= std::abs(x_mid)) {
        const Envelope pc = MidProfile(*xc);
        const int i = pc.index(*sn);
        if (i >= 0 && i < pc.size() && !std::isnan(pc.z[i])) p_sn = pc.p[i];
      }
      Set(kSubnasale, p_sn, sn_conf, "curvature");
      if (!ls || *ls > *sn - 3.0) {
        // No peak, or one up at the nose (a profile off the midline can pass the nostril): the
        // upper lip then is the most protruding point between the mouth and 3 mm under that
        // corner.
        ls = ArgBest(prof, y_st_up + 0.5, *sn - 3.0, true, [&](double t) { return prof.at(t); });
        ls_conf = 0.6;
      }
    } else {
      found_.erase(std::string(kSubnasale));
      Note("subnasale: no valley or corner between the upper lip and the nose tip");
    }
    if (ls) {
      const auto b = VermilionBorder(prof, y_st_up, *ls, +1);
      const double conf = b ? 0.8 : ls_conf;
      const char* cue = b ? "colour" : "curvature";
      Eigen::Vector3d p_ls = b ? ProfilePoint(prof, *b) : prof.p[prof.index(*ls)];
      // Lips slid further sideways than their corners (not a mouth moved as a whole): labrale
      // superius is the middle of the upper lip's arc at its own height, the crest of that
      // section refitted about its vertex, not the lips' middle from the section 2.5 mm above
      // the opening: the skin above the lip holds its border back (synthetic mouth_left /
      // right: the lip moves about 1 mm further near the opening than at the border), and the
      // window about the corners' midpoint pulls the first vertex outward (it reaches further
      // past the crest on the inner side; the arc falls off faster than a parabola toward the
      // corners). Not for a mouth moved as a whole: on ICT mouthLeft / mouthRight the refit
      // goes inward of the lips' middle.
      if (outward && !shifted) p_ls = OwnHeightCrest(p_ls, x_mid, x_corners);
      Set(kLabraleSuperius, p_ls, conf, cue);
    } else {
      Note("labrale superius: no upper-lip peak above the stomion");
    }
    // The lower lip, walking down from the lower side of the mouth opening.
    const auto li = WalkExtreme(prof_low, y_st_low - 0.5, y_st_low - 25.0, true, 0.8);
    if (!li) {
      Note("labrale inferius: no lower-lip peak below the stomion");
      return;
    }
    const auto d57 = PriorMean({57});
    const bool grey = !mesh_.has_colors() && !mesh_.has_texture();
    if (const auto b = VermilionBorder(prof_low, y_st_low, *li, -1)) {
      Set(kLabraleInferius, ProfilePoint(prof_low, *b), 0.8, "colour");
    } else if (const auto tu = grey ? TurnUnder(prof_low, *li, -1) : std::nullopt;
               tu && (!d57 || std::abs(d57->y() - *tu) < 6.0)) {
      // A mesh without colour does not show the vermilion line; the lower lip's edge is where
      // its front turns under toward the mentolabial sulcus: the sharpest convex bend of the
      // profile below the lip's peak.
      Set(kLabraleInferius, prof_low.p[prof_low.index(*tu)], 0.6, "curvature");
    } else if (grey && d57 && d57->y() < *li && d57->y() > *li - 8.0 &&
               !std::isnan(prof_low.at(d57->y()))) {
      // No clear bend: dlib's lower-lip point (which sees the shading of the lip's underside)
      // gives its height on the profile, when it lies within 8 mm under the lip's peak. (With
      // colour but no contrast: the peak; dlib's lower lip is 3..6 mm off on the textured
      // synthetic faces.)
      Set(kLabraleInferius, prof_low.p[prof_low.index(d57->y())], 0.6, "dlib");
    } else {
      Set(kLabraleInferius, prof_low.p[prof_low.index(*li)], 0.6, "curvature");
    }
    // The lower lip's midpoint likewise at its own height (not where the jaw moved it: then
    // x_low is the lower lip's own crest already).
    if (outward && !shifted && x_low == x_mid) {
      auto& c = found_.at(std::string(kLabraleInferius));
      c.head = OwnHeightCrest(c.head, x_low, x_corners);
    }
    // Pogonion: most protruding chin point below the mentolabial sulcus (the deepest point
    // below the lower lip), on the face's midline.
    std::optional<double> sulcus = WalkExtreme(prof_, *li - 2.0, *li - 40.0, false, 0.5);
    const double top = sulcus ? *sulcus - 1.0 : *li - 12.0;
    double bottom = top - 60.0;
    for (int i = std::max(0, prof_.index(bottom)); i < prof_.size(); ++i)
      if (!std::isnan(prof_.z[i])) {
        bottom = std::max(bottom, prof_.param(i) + 3.0);  // away from the scan's lower border
        break;
      }
    auto pg = ArgBest(prof_, bottom, top, true, [&](double t) { return prof_.at(t); });
    if (pg && *pg < top - 0.5) {
      Set(kPogonion, prof_.p[prof_.index(*pg)], 0.7, "curvature");
    } else {
      Note("pogonion: no chin protrusion below the lower lip");
    }
  }

  // The chin's lateral position: the crest of a parabola fitted to the front of the
  // horizontal section at height `y` (+-12 mm about the face's midline); NaN without one.
  double ChinCrest(double y) {
    const Eigen::Vector3d lo(-20, y - 2, -200), hi(20, y + 2, 200);
    const Envelope e =
        MakeEnvelope(PlaneSection(H_, mesh_.F, 1, y, 0.2, lo, hi), 0, 2, -12.0, 12.0, 0.5);
    const auto crest = EnvelopeCrest(e, 0.0, 0.0, 24);
    return crest && std::abs(*crest) < 12.0 ? *crest : kNaN;
  }

  // The columella's lateral position just above the subnasale (height `y_sn`): its crest
  // (the front of a horizontal section, between the nostrils) followed down from the nose
  // tip (height `yp`) in 0.5 mm steps to 0.5 mm above `y_sn`, each section's front-most point
  // within 4 mm of the one above; the crest is the middle of the front band within 0.3 mm of
  // that point (a flat or double-domed columella has no single maximum: the argmax jumps
  // 2.4 mm between sections on ICT). nullopt where a section shows no crest in its window.
  std::optional<double> ColumellaX(double y_sn, double yp) {
    double xc = 0.0;
    for (double y = yp - 2.0; y >= y_sn + 0.5 - 1e-9; y -= 0.5) {
      const Eigen::Vector3d lo(xc - 8, y - 2, -200), hi(xc + 8, y + 2, 200);
      const Envelope e = MakeEnvelope(PlaneSection(H_, mesh_.F, 1, y, 0.2, lo, hi), 0, 2,
                                      xc - 6.0, xc + 6.0, 0.25);
      const auto t = ArgBest(e, xc - 4.0, xc + 4.0, true, [&](double u) { return e.at(u); });
      if (!t || std::abs(*t - (xc - 4.0)) < 2 * e.bin || std::abs(*t - (xc + 4.0)) < 2 * e.bin)
        return std::nullopt;
      const double z_top = e.at(*t);
      double a = *t, b = *t;
      while (a - e.bin > xc - 6.0 && e.at(a - e.bin) > z_top - 0.3) a -= e.bin;
      while (b + e.bin < xc + 6.0 && e.at(b + e.bin) > z_top - 0.3) b += e.bin;
      xc = 0.5 * (a + b);
    }
    return xc;
  }

  // A lip midpoint `p` on the profile x = `x_from` moved to the crest of its own height's
  // section (refitted three times about the vertex), when that crest still lies outward of
  // the corners' midpoint `x_corners`; else `p`.
  Eigen::Vector3d OwnHeightCrest(const Eigen::Vector3d& p, double x_from, double x_corners) {
    const auto xs = ArcCrest(p.y(), x_from, 0.0, 3);
    if (!xs || !((*xs - x_corners) * x_corners > 0.0)) return p;
    const Envelope pl = MidProfile(*xs);
    const int i = pl.index(p.y());
    if (i < 0 || i >= pl.size() || std::isnan(pl.z[i])) return p;
    return ProfilePoint(pl, p.y());
  }

  // The crest (x) of the front of the horizontal section at height y: the vertex of a parabola
  // fitted to its envelope within 8 mm of `x_from` (the dz/dx `chord_slope` taken off), then
  // `refits` times about the last vertex while it stays within 6 mm of `x_from`; nullopt
  // without a crest.
  std::optional<double> ArcCrest(double y, double x_from, double chord_slope, int refits) {
    constexpr double kHalf = 8.0;
    const Eigen::Vector3d lo(x_from - 16, y - 2, -200), hi(x_from + 16, y + 2, 200);
    const auto sec = PlaneSection(H_, mesh_.F, 1, y, 0.2, lo, hi);
    std::optional<double> x;
    double xc = x_from;
    for (int it = 0; it <= refits; ++it) {
      const Envelope e = MakeEnvelope(sec, 0, 2, xc - kHalf, xc + kHalf, 0.5);
      const auto f = EnvelopeCrest(e, xc, chord_slope, 12);
      if (!f || std::abs(xc + *f - x_from) >= 6.0) break;
      x = xc = xc + *f;
    }
    return x;
  }

  // The lips' midline: a sideways expression moves the middle of the lips further than their
  // corners, so the corners' midpoint `x0` lags. The upper lip arcs forward around the teeth:
  // the crest of a parabola fitted to its front envelope (horizontal section 2.5 mm above the
  // opening, +-8 mm about x0) is its midline; x0 where the fit has no crest within 6 mm.
  // A mouth moved sideways as a whole wraps around the face: its far corner lies well behind
  // its near one, and the lip's middle is its apex in front of the line between the corners
  // (`chord_slope`, dz/dx; the tangent there is parallel to that line), not the crest in
  // depth, which the face's own curvature pulls toward the near corner (ICT mouthLeft: the
  // corners' midpoint is 5.3 mm short of the lips' middle). On a parabolic arc the apex is
  // the corners' midpoint. `side` -1: the lower lip's arc (2.5 mm under the opening).
  double LipCrest(const std::vector<int>& L, double x0, double chord_slope, bool shifted,
                  int side = 1) {
    double y_up = -std::numeric_limits<double>::infinity();
    for (int v : L)
      if (std::abs(H_(v, 0) - x0) < 3.0) y_up = std::max(y_up, side * H_(v, 1));
    if (!std::isfinite(y_up)) return x0;
    const double y = side * (y_up + 2.5);
    const auto fit = ArcCrest(y, x0, chord_slope, 0);
    if (!fit) return x0;
    // Outward (the lips slid further than their corners) only for a mouth that has moved: on
    // a centred mouth the crest is the noise of a flat arc.
    const double crest = *fit - x0;
    if (std::abs(crest) >= 6.0) return x0;
    if (std::abs(x0) > 1.5 && crest * x0 > 0.0) return x0 + crest;
    // Inward: the arc's middle stayed nearer the face's midline than the corners' midpoint
    // (a one-sided smile); it is taken, but not past the midline. Not for a mouth that has
    // moved sideways as a whole: there the face's own curvature pulls the crest inward.
    if (shifted) return x0;  // an apex inward of the corners' midpoint: noise
    return x0 > 0.0 ? std::clamp(x0 + crest, 0.0, x0) : std::clamp(x0 + crest, x0, 0.0);
  }

  // The lip's edge on a profile without colour: from the lip's peak `t_peak` away from the
  // mouth (dir -1 down for the lower lip), the sharpest convex bend D_1.5 (the front turning
  // under) within 1..6 mm (the peak lies mid-vermilion, whose height is ~8..10 mm: Farkas);
  // nullopt when no bend there reaches 0.3 mm or the sharpest bend is at the window's end (the
  // edge lies further on: a bulging lip, not a vermilion edge).
  std::optional<double> TurnUnder(const Envelope& prof, double t_peak, int dir) {
    constexpr double kW = 1.5;
    const double a = t_peak + dir * 1.0, b = t_peak + dir * 6.0;
    const auto t = ArgBest(prof, std::min(a, b), std::max(a, b), true,
                           [&](double u) { return Concavity(prof, u, kW); });
    if (!t || !(Concavity(prof, *t, kW) > 0.3) || std::abs(*t - b) < 2 * prof.bin) return std::nullopt;
    return t;
  }

  // Labrale superius / inferius are the midpoints of the vermilion lines (Farkas): the lip's
  // red ends there. The red lies between the opening `t_open` and the border, so the lip's
  // colour is its reddest point (CIELAB a*) from the opening to the lip's peak `t_peak`, not
  // the peak's own: a peak on the border, or past it on the skin (a frame tilted a few
  // degrees turns a flat lip's front; a shallow valley above the lip lets the walk to the
  // peak run on toward the nose), is only half red or not red at all. Walking the profile
  // from that point away from the mouth (dir +1 up, -1 down), where a* first falls below the
  // midpoint between the lip's and the skin's (the least red point 6..14 mm beyond the peak);
  // nullopt without colour or contrast (< 6 a*). (The peak's own a* and the last bin above the
  // threshold, by the nearest vertex: synthetic labrale superius / inferius 0.77 / 0.77 mm
  // mean, 0.58 / 0.49 now.)
  std::optional<double> VermilionBorder(const Envelope& prof, double t_open, double t_peak,
                                        int dir) {
    if (!opt_.use_colour || (!mesh_.has_colors() && !mesh_.has_texture())) return std::nullopt;
    if (lab_.rows() == 0) lab_ = VertexLab(mesh_);
    if (lab_.rows() == 0) return std::nullopt;
    // a* at the profile's bin i: a Gaussian-weighted mean of the vertices' (sigma 0.7 mm,
    // within 2 mm), not the nearest vertex's, so the border falls between vertices.
    std::vector<int> near;
    auto redness_at = [&](int i) {
      if (i < 0 || i >= prof.size() || std::isnan(prof.z[i])) return kNaN;
      grid_->Radius(prof.p[i], 2.0, &near);
      double sw = 0.0, sa = 0.0;
      for (int v : near) {
        const double w = std::exp(-(H_.row(v).transpose() - prof.p[i]).squaredNorm() / (2 * 0.49));
        sw += w;
        sa += w * lab_(v, 1);
      }
      return sw > 0.0 ? sa / sw : kNaN;
    };
    auto redness = [&](double t) { return redness_at(prof.index(t)); };
    double a_lip = kNaN;
    int i_red = prof.index(t_peak);
    for (int i = prof.index(t_open); dir * (i - prof.index(t_peak)) <= 0; i += dir) {
      const double a = redness_at(i);
      if (!std::isnan(a) && !(a <= a_lip)) a_lip = a, i_red = i;
    }
    double a_skin = kNaN;
    for (double d = 6.0; d <= 14.0; d += prof.bin) {
      const double a = redness(t_peak + dir * d);
      if (!std::isnan(a) && !(a >= a_skin)) a_skin = a;
    }
    if (std::isnan(a_lip) || std::isnan(a_skin) || a_lip - a_skin < 6.0) return std::nullopt;
    const double thr = 0.5 * (a_lip + a_skin);
    // The crossing of the threshold, linearly interpolated between the last bin above it and
    // the first below.
    std::optional<double> last;
    double a_last = kNaN;
    const int n_max = static_cast<int>(14.0 / prof.bin);
    for (int k = 0, i = i_red; k <= n_max; ++k, i += dir) {
      const double a = redness_at(i);
      if (std::isnan(a)) continue;
      if (a < thr)
        return last ? *last + (prof.param(i) - *last) * (a_last - thr) / (a_last - a) : last;
      last = prof.param(i);
      a_last = a;
    }
    return std::nullopt;
  }

  // The profile's point at parameter t, linearly interpolated between the two nearest bins'
  // points (the one defined bin's where the other is empty).
  static Eigen::Vector3d ProfilePoint(const Envelope& e, double t) {
    const double u = (t - e.start) / e.bin - 0.5;
    const int i0 = static_cast<int>(std::floor(u));
    const double f = u - i0;
    const bool ok0 = i0 >= 0 && i0 < e.size() && !std::isnan(e.z[i0]);
    const bool ok1 = i0 + 1 >= 0 && i0 + 1 < e.size() && !std::isnan(e.z[i0 + 1]);
    if (ok0 && ok1) return (1 - f) * e.p[i0] + f * e.p[i0 + 1];
    if (ok0) return e.p[i0];
    if (ok1) return e.p[i0 + 1];
    return e.p[std::clamp(e.index(t), 0, e.size() - 1)];
  }

  // Mean of the image cue's points (head frame) with these dlib indices; nullopt unless all
  // of them back-projected.
  std::optional<Eigen::Vector3d> PriorMean(std::initializer_list<int> ks) const {
    if (!priors_) return std::nullopt;
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (int k : ks) {
      if (!(*priors_)[k]) return std::nullopt;
      m += *(*priors_)[k];
    }
    return m / static_cast<double>(ks.size());
  }

  // The point where the loop crosses x = x0 with the largest (upper) or smallest y.
  Eigen::Vector3d MidlineOnLoop(const std::vector<int>& L, int near, double x0 = 0.0,
                                bool upper = true) {
    const int n = static_cast<int>(L.size());
    bool any = false;
    Eigen::Vector3d best = H_.row(near).transpose();
    for (int k = 0; k < n; ++k) {
      const int a = L[k], b = L[(k + 1) % n];
      const double xa = H_(a, 0) - x0, xb = H_(b, 0) - x0;
      if (!((xa <= 0 && xb > 0) || (xa > 0 && xb <= 0))) continue;
      const double t = -xa / (xb - xa);
      const Eigen::Vector3d p = (1 - t) * H_.row(a).transpose() + t * H_.row(b).transpose();
      if (!any || (upper ? p.y() > best.y() : p.y() < best.y())) best = p;
      any = true;
    }
    return best;
  }

  void Alare() {
    if (!Has(kPronasale) || !Has(kSubnasale)) return;
    // Alare is the most lateral point of the ala (Farkas), where its lateral wall meets the
    // cheek: the alar groove seen on horizontal sections. The groove runs around the ala from
    // its base (below the subnasale level on some noses) up to the tip's level, and along it
    // the lateral offset is flat near the extreme (within 0.5 mm over 7 mm of height), so the
    // most lateral single point is no estimate of its height: the groove is traced as a chain
    // over the sections and a parabola x(y) fitted to it near the seed; its vertex is alare's
    // height.
    const double y_sn = Get(kSubnasale).y(), y_prn = Get(kPronasale).y();
    // The seed window: the lower part of the nose, from just under the subnasale level to
    // half way up to the tip (higher, the nasal-cheek junction also looks like a groove and
    // lies further out); the chain then follows the groove beyond it.
    const double y0 = y_sn, y1 = y0 + 0.5 * (y_prn - y_sn) - 2.0;
    const double ylo = y_sn - 6.0, yhi = y_prn + 2.0;
    // Only the triangles around the nose are cut (speed on dense scans).
    std::vector<int> tris;
    for (int f = 0; f < mesh_.num_faces(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int v = mesh_.F(f, k);
        if (std::abs(H_(v, 0)) < 46 && H_(v, 1) > ylo - 4 && H_(v, 1) < yhi + 4 && H_(v, 2) > -80) {
          tris.push_back(f);
          break;
        }
      }
    }
    RowMatrixX3i F(tris.size(), 3);
    for (size_t i = 0; i < tris.size(); ++i) F.row(i) = mesh_.F.row(tris[i]);
    std::vector<Envelope> slices;
    std::vector<double> ys;
    for (double y = ylo; y <= yhi; y += 0.5) {
      const Eigen::Vector3d lo(-45, y - 3, -80), hi(45, y + 3, 40);
      slices.push_back(
          MakeEnvelope(PlaneSection(H_, F, 1, y, 0.2, lo, hi), 0, 2, -45.0, 45.0, 0.4));
      ys.push_back(y);
    }
    const int n = static_cast<int>(slices.size());
    constexpr int kb = 3;  // the bend's stencil: points 3 bins (1.2 mm) either side
    for (int side : {1, -1}) {
      // Per section: the groove at the 3 mm scale (robust), then the foot of the ala's wall
      // near it. At 3 mm the groove's minimum wanders over the whole crease, between the
      // wall's foot (alare) and, about 2 mm further out and back, where the crease meets the
      // cheek: two concave bends, either of them the sharper.
      std::vector<double> conc(n, kNaN);
      std::vector<Eigen::Vector3d> pt(n, Eigen::Vector3d::Constant(kNaN));
      std::vector<double> fx(n, kNaN);
      // Per section, the bins of the bend window (first, last; -1 where none).
      std::vector<std::pair<int, int>> win_bins(n, {-1, -1});
      for (int k = 0; k < n; ++k) {
        const Envelope& e = slices[k];
        const double a = side > 0 ? 6.0 : -32.0, b = side > 0 ? 32.0 : -6.0;
        auto g = ArgBest(e, a, b, false, [&](double t) { return Concavity(e, t, 3.0); });
        if (!g) continue;
        conc[k] = Concavity(e, *g, 3.0);
        pt[k] = e.p[e.index(*g)];
        // The section's bend (Menger curvature of three points +-1.2 mm apart, > 0 concave)
        // at each bin from 3 mm medial to 2 mm lateral of the groove: the most medial local
        // maximum of at least a quarter of the largest (and 0.08 / mm) is the wall's foot.
        const int ig = e.index(*g);
        std::vector<std::pair<int, double>> bend;
        for (int i = ig - 8; i <= ig + 8; ++i) {
          if (side * (e.param(i) - *g) < -3.0 || side * (e.param(i) - *g) > 2.0) continue;
          if (const auto b = SectionBend(e, i, kb)) bend.push_back({i, *b});
        }
        const int foot = MostMedialBend(bend, side);
        if (foot >= 0) {
          pt[k] = e.p[foot];
          // The foot's lateral offset for the height fit below, between bins: the vertex of
          // the parabola through the bend at the foot's bin and its two neighbours. Near alare
          // the offset varies by only 0.3 mm over 4 mm of height, so the 0.4 mm bins alone
          // moved the fitted height by 1-2 mm.
          fx[k] = pt[k].x();
          const auto j = std::find_if(bend.begin(), bend.end(),
                                      [&](const auto& b) { return b.first == foot; });
          if (j != bend.begin() && j + 1 != bend.end() && (j - 1)->first == foot - 1 &&
              (j + 1)->first == foot + 1) {
            const double bm = (j - 1)->second, b0 = j->second, bp = (j + 1)->second;
            const double den = bm - 2 * b0 + bp;
            if (den < 0)
              fx[k] = e.param(foot) + std::clamp(0.5 * (bm - bp) / den, -0.5, 0.5) * e.bin;
          }
        }
        if (!bend.empty()) win_bins[k] = {bend.front().first, bend.back().first};
      }
      // The seed: as before, among the seed window's grooves at least half as deep as its
      // deepest (a sneer's or smile's cheek crease beside the nose is shallower than the alar
      // groove), the most lateral.
      double deepest = 0.0;
      for (int k = 0; k < n; ++k)
        if (ys[k] >= y0 - 2.0 && ys[k] <= y1 + 2.0 && !std::isnan(conc[k]))
          deepest = std::min(deepest, conc[k]);
      int seed = -1;
      for (int k = 0; k < n; ++k) {
        if (ys[k] < y0 - 2.0 || ys[k] > y1 + 2.0 || !(conc[k] <= -0.6) || conc[k] > 0.5 * deepest)
          continue;
        if (seed < 0 || side * pt[k].x() > side * pt[seed].x()) seed = k;
      }
      if (seed < 0) {
        Note(std::string("alare: no alar groove on the ") + (side > 0 ? "left" : "right"));
        continue;
      }
      // The chain: from the seed up and down while the groove stays continuous (at most 1 mm
      // sideways per 0.5 mm section, deep enough; up to two sections missing at a hole).
      std::vector<int> chain = {seed};
      for (int dir : {1, -1}) {
        int last = seed, gap = 0;
        for (int k = seed + dir; k >= 0 && k < n; k += dir) {
          const bool ok =
              conc[k] <= -0.5 && std::abs(pt[k].x() - pt[last].x()) <= 1.0 * std::abs(k - last);
          if (ok) {
            chain.push_back(k);
            last = k;
            gap = 0;
          } else if (++gap > 2) {
            break;
          }
        }
      }
      std::sort(chain.begin(), chain.end());
      // The wall's foot again, on the bend averaged over the chain's sections within kAvg mm of
      // a section's height (bin by bin, the same 1.2 mm stencil): on a coarse mesh a single
      // section's bend depends on where the plane cuts the triangles, and the foot's bend (a
      // vertex on the wall above the crease's flat lateral part) comes and goes between
      // sections while the crease's outer edge stays; the average keeps both.
      // The foot between bins then is the bend-weighted mean bin of the hump around that
      // bin (the contiguous bins with at least 0.4 of the largest bend): a rounded groove's
      // bend is a broad hump, 2-3 mm wide and flat on top, whose largest bin comes and goes
      // with the mesh while its middle stays (docs/method/landmarks-cues.md).
      const double kAvg = 3.5;
      auto avg_foot = [&](int kc) -> std::optional<double> {
        const auto [i0, i1] = win_bins[kc];
        if (i0 < 0) return std::nullopt;
        std::vector<double> sum(i1 - i0 + 1, 0.0);
        std::vector<int> cnt(i1 - i0 + 1, 0);
        for (int k : chain) {
          if (std::abs(ys[k] - ys[kc]) > kAvg + 1e-9) continue;
          const Envelope& e = slices[k];
          for (int i = i0; i <= i1; ++i) {
            if (const auto b = SectionBend(e, i, kb)) {
              sum[i - i0] += *b;
              cnt[i - i0] += 1;
            }
          }
        }
        std::vector<std::pair<int, double>> avg;
        for (int i = i0; i <= i1; ++i)
          if (cnt[i - i0] >= 2) avg.push_back({i, sum[i - i0] / cnt[i - i0]});
        const int foot = MostMedialBend(avg, side);
        if (foot < 0 || std::isnan(slices[kc].p[foot].x())) return std::nullopt;
        double bmax = 0.0;
        for (const auto& [i, b] : avg) bmax = std::max(bmax, b);
        const double thr = 0.4 * bmax;
        size_t ja = 0;
        while (avg[ja].first != foot) ++ja;
        size_t jb = ja;
        while (ja > 0 && avg[ja - 1].first == avg[ja].first - 1 && avg[ja - 1].second >= thr) --ja;
        while (jb + 1 < avg.size() && avg[jb + 1].first == avg[jb].first + 1 &&
               avg[jb + 1].second >= thr)
          ++jb;
        double sw = 0.0, si = 0.0;
        for (size_t j = ja; j <= jb; ++j) {
          sw += avg[j].second;
          si += avg[j].second * avg[j].first;
        }
        return si / sw;  // sw > 0: the foot's own bend is at least 0.08 / mm
      };
      Eigen::Vector3d best = pt[seed];
      double conf = 0.6;
      // The fit over the chain near the seed's height, then again about the vertex found (the
      // groove far from alare bends with the cheek or the nose's side): weighted least squares
      // out to 7.5 mm, each row scaled by exp(-u^2 / (2 kSigma^2)), so the squared residuals
      // are weighted by a Gaussian of kSigma / sqrt(2) = 2.8 mm standard deviation. (A hard
      // window of +-5 mm put alare's height where the chain's ends fell: its 4..6 mm variants
      // flipped which faces missed 2 mm, e.g. identity 3 mouth_left's alare_l 2 mm low, pulled
      // by the groove's flat stretch below; kSigma 3.5..5 mm and reaches of 6..9 mm did the
      // same as the values kept.)
      constexpr double kSigma = 4.0, kReach = 7.5;
      double yc = pt[seed].y();
      for (int it = 0; it < 3; ++it) {
        std::vector<int> win;
        for (int k : chain)
          if (std::abs(pt[k].y() - yc) <= kReach) win.push_back(k);
        if (win.size() < 7) break;
        Eigen::MatrixXd A(win.size(), 3);
        Eigen::VectorXd bx(win.size());
        for (size_t i = 0; i < win.size(); ++i) {
          const double u = pt[win[i]].y() - yc;
          const double w = std::exp(-0.5 * u * u / (kSigma * kSigma));
          A.row(i) << w, w * u, w * u * u;
          bx(i) = w * side * (std::isnan(fx[win[i]]) ? pt[win[i]].x() : fx[win[i]]);
        }
        const Eigen::Vector3d c = A.colPivHouseholderQr().solve(bx);
        if (!(c(2) < 0)) break;
        const double yv = yc - c(1) / (2 * c(2));
        if (!(yv >= pt[win.front()].y() && yv <= pt[win.back()].y())) break;
        int kn = win.front();  // the section nearest the vertex
        for (int k : win)
          if (std::abs(pt[k].y() - yv) < std::abs(pt[kn].y() - yv)) kn = k;
        best = pt[kn];
        conf = 0.7;
        yc = yv;
      }
      {
        // The averaged foot in the chain's section nearest the height found, on the section's
        // envelope between its bins.
        int kc = -1;
        for (int k : chain)
          if (kc < 0 || std::abs(ys[k] - best.y()) < std::abs(ys[kc] - best.y())) kc = k;
        if (const auto f = kc >= 0 ? avg_foot(kc) : std::nullopt) {
          const Envelope& e = slices[kc];
          const int fa = static_cast<int>(std::floor(*f));
          const double u = *f - fa;
          best = e.p[fa];
          if (u > 0.0 && fa + 1 < e.size() && !std::isnan(e.p[fa + 1].x()))
            best = (1.0 - u) * e.p[fa] + u * e.p[fa + 1];
        }
      }
      Set(side > 0 ? kAlareL : kAlareR, best, conf, "curvature");
    }
  }

  void Eyes() {
    if (!Has(kPronasale)) return;
    const double y_ref = Has(kNasion) ? Get(kNasion).y() : Get(kPronasale).y() + 35.0;
    for (int side : {1, -1}) {
      const auto& loop = side > 0 ? eye_loop_l_ : eye_loop_r_;
      std::string_view en = side > 0 ? kEndocanthionL : kEndocanthionR;
      std::string_view ex = side > 0 ? kExocanthionL : kExocanthionR;
      if (loop) {
        int in = -1, out = -1;
        for (int v : loop->loop) {
          const double ax = side * H_(v, 0);
          if (in < 0 || ax < side * H_(in, 0)) in = v;
          if (out < 0 || ax > side * H_(out, 0)) out = v;
        }
        Set(en, H_.row(in).transpose(), 0.85, "boundary");
        Set(ex, H_.row(out).transpose(), 0.85, "boundary");
        continue;
      }
      // Colour, then creases: each pair must look like an eye and, with the image cue, lie at
      // the level of dlib's eye (a closed eye has no sclera, and the colour cue then finds the
      // brow; the lid crease is still there).
      if (opt_.use_colour && EyeFromColour(side, y_ref, en, ex) && EyePairOk(side, en, ex)) continue;
      if (EyeFromCreases(side, y_ref, en, ex) && EyePairOk(side, en, ex)) continue;
      found_.erase(std::string(en));
      found_.erase(std::string(ex));
    }
    // Symmetry: the eye corners barely move with an expression and mirror each other about
    // the mid-sagittal plane. A closed eye (blink) has neither sclera nor a clean fissure; where
    // the other eye was found by a stronger cue (its boundary or colour) and this one's pair
    // is missing, weaker, and more than 4 mm from the mirror image, the mirror image is taken.
    auto strength = [&](std::string_view n) {
      if (!Has(n)) return 0;
      const std::string& c = found_.at(std::string(n)).cue;
      return c == "boundary" ? 3 : c == "colour" ? 2 : 1;
    };
    auto mirror = [](Eigen::Vector3d p) {
      p.x() = -p.x();
      return p;
    };
    for (int side : {1, -1}) {
      std::string_view en = side > 0 ? kEndocanthionL : kEndocanthionR;
      std::string_view ex = side > 0 ? kExocanthionL : kExocanthionR;
      std::string_view on = side > 0 ? kEndocanthionR : kEndocanthionL;
      std::string_view ox = side > 0 ? kExocanthionR : kExocanthionL;
      const int s_this = strength(en), s_other = strength(on);
      if (s_other < 2 || s_this >= s_other) continue;
      const Eigen::Vector3d mn = mirror(Get(on)), mx = mirror(Get(ox));
      if (s_this > 0 && std::max((Get(en) - mn).norm(), (Get(ex) - mx).norm()) <= 4.0) continue;
      Note(std::string("eye corners: the ") + (side > 0 ? "left" : "right") +
           " pair mirrored from the other eye (" + (s_this ? "its own cue disagreed" : "no own cue") +
           ")");
      Set(en, mn, 0.5, "symmetry");
      Set(ex, mx, 0.5, "symmetry");
    }
  }

  // An eye-corner pair is plausible: 18..40 mm wide (Farkas' ex-en is 26..36 mm), level
  // within 0.3 of its width, the medial corner on its own side of the midline.
  bool EyePairOk(int side, std::string_view en, std::string_view ex) {
    if (!Has(en) || !Has(ex)) return false;
    const Eigen::Vector3d a = Get(en), b = Get(ex);
    const double width = side * (b.x() - a.x());
    const bool ok = width > 18.0 && width < 40.0 &&
                    std::abs(b.y() - a.y()) < 0.3 * width + 2.0 && side * a.x() > 0.0;
    if (!ok)
      Note(std::string("eye corners: the ") + found_.at(std::string(en)).cue + " pair on the " +
           (side > 0 ? "left" : "right") + " is not an eye (width " + std::to_string(width) +
           " mm); next cue");
    return ok;
  }

  // The open eye (sclera and iris) differs from the skin around it in colour: the connected
  // set of orbit vertices far from the median skin colour (CIELAB distance > 15) nearest the
  // canthal level; its medial / lateral ends are the eye corners. Brows (also far from skin)
  // lie higher and are skipped.
  bool EyeFromColour(int side, double y_ref, std::string_view en, std::string_view ex) {
    constexpr double kEyeColourMin = 15.0;  // CIELAB distance from the skin's median
    if (!mesh_.has_colors() && !mesh_.has_texture()) return false;
    if (lab_.rows() == 0) lab_ = VertexLab(mesh_);
    if (lab_.rows() == 0) return false;
    std::vector<int> region;
    const double zt = Get(kPronasale).z();
    for (int i = 0; i < H_.rows(); ++i) {
      const double ax = side * H_(i, 0), y = H_(i, 1), z = H_(i, 2);
      if (ax > 4.0 && ax < 75.0 && y > y_ref - 35.0 && y < y_ref + 25.0 && z > zt - 75.0)
        region.push_back(i);
    }
    if (region.size() < 50) return false;
    Eigen::Vector3d skin;
    for (int c = 0; c < 3; ++c) {
      std::vector<double> v;
      for (int i : region) v.push_back(lab_(i, c));
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      skin[c] = v[v.size() / 2];
    }
    if (nb_.empty()) nb_ = VertexNeighbors(mesh_);
    std::vector<char> mark(mesh_.num_vertices(), 0);
    for (int i : region)
      if ((lab_.row(i).transpose() - skin).norm() > kEyeColourMin) mark[i] = 1;
    std::vector<char> seen(mesh_.num_vertices(), 0);
    std::vector<int> best;
    double best_y = std::numeric_limits<double>::infinity();
    const auto eye = side > 0 ? PriorMean({42, 43, 44, 45, 46, 47})
                              : PriorMean({36, 37, 38, 39, 40, 41});
    for (int s0 : region) {
      if (!mark[s0] || seen[s0]) continue;
      std::vector<int> comp;
      std::queue<int> q;
      q.push(s0);
      seen[s0] = 1;
      while (!q.empty()) {
        const int v = q.front();
        q.pop();
        comp.push_back(v);
        for (int w : nb_[v])
          if (mark[w] && !seen[w]) seen[w] = 1, q.push(w);
      }
      double xmin = 1e30, xmax = -1e30, ysum = 0;
      for (int v : comp) {
        xmin = std::min(xmin, side * H_(v, 0));
        xmax = std::max(xmax, side * H_(v, 0));
        ysum += H_(v, 1);
      }
      const double ext = xmax - xmin, cy = ysum / comp.size();
      if (ext < 14.0 || ext > 50.0 || comp.size() < 20) continue;
      // An open eye shows sclera, lighter than the skin; a brow or lashes are only darker.
      int light = 0;
      for (int v : comp) light += lab_(v, 0) > skin[0] + 8.0;
      if (light < 5) continue;
      if (cy < y_ref - 30.0) continue;
      // With the image cue, the component nearest dlib's eye (a scan's shading and texture
      // noise make patches under the eye too); else the lowest (the brows lie higher).
      double key = cy;
      if (eye) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (int v : comp) mean += H_.row(v).transpose();
        key = (mean / comp.size() - *eye).head<2>().norm();
        if (key > kScleraFromDlibMm) continue;
      }
      if (key < best_y) {
        best_y = key;
        best = std::move(comp);
      }
    }
    if (best.empty()) return false;
    // The corners: the component's ends to within a fraction of an edge. Its extreme vertices
    // lie up to an edge short of where the colour crosses the threshold (on 20k-vertex
    // synthetic faces 1.0 mm lateral of the medial corner on average, 0.5 mm medial of the
    // lateral one); the crossings on the edges leaving the component are interpolated
    // linearly in the colour distance.
    auto dist = [&](int v) { return (lab_.row(v).transpose() - skin).norm(); };
    Eigen::Vector3d in_p, out_p;
    double in_x = std::numeric_limits<double>::infinity(), out_x = -in_x;
    auto consider = [&](const Eigen::Vector3d& q) {
      const double ax = side * q.x();
      if (ax < in_x) in_x = ax, in_p = q;
      if (ax > out_x) out_x = ax, out_p = q;
    };
    for (int v : best) {
      const Eigen::Vector3d hv = H_.row(v).transpose();
      consider(hv);
      const double dv = dist(v);
      for (int w : nb_[v]) {
        if (mark[w]) continue;
        const double dw = dist(w);
        if (!(dv > dw)) continue;
        const double t = std::clamp((dv - kEyeColourMin) / (dv - dw), 0.0, 1.0);
        consider(hv + t * (H_.row(w).transpose() - hv));
      }
    }
    Set(en, in_p, 0.75, "colour");
    Set(ex, out_p, 0.75, "colour");
    return true;
  }

  // The palpebral fissure as the largest connected set of concave crease vertices in the
  // orbit region; its medial / lateral ends are the eye corners.
  bool EyeFromCreases(int side, double y_ref, std::string_view en, std::string_view ex) {
    std::vector<int> region;
    const double zt = Has(kPronasale) ? Get(kPronasale).z() : 0.0;
    for (int i = 0; i < H_.rows(); ++i) {
      const double ax = side * H_(i, 0), y = H_(i, 1), z = H_(i, 2);
      if (ax > 6.0 && ax < 75.0 && y > y_ref - 35.0 && y < y_ref + 12.0 && z > zt - 75.0)
        region.push_back(i);
    }
    if (region.empty()) return false;
    CurvatureOptions co;
    co.radius_mm = opt_.curvature_radius_mm;
    co.mm_per_unit = frame_.mm_per_unit;
    const Curvature cv = ComputeCurvature(mesh_, co, &region);
    if (nb_.empty()) nb_ = VertexNeighbors(mesh_);
    std::vector<char> crease(mesh_.num_vertices(), 0);
    for (int i : region) {
      // A valley or pit: strongly concave across (k2 < 0 and dominant).
      if (!std::isnan(cv.k2[i]) && cv.k2[i] < -0.12 && cv.shape_index[i] < -0.25) crease[i] = 1;
    }
    std::vector<int> comp(mesh_.num_vertices(), -1);
    int best_comp = -1;
    double best_score = 0.0;
    std::vector<std::vector<int>> comps;
    for (int s : region) {
      if (!crease[s] || comp[s] >= 0) continue;
      std::vector<int> members;
      std::queue<int> q;
      q.push(s);
      comp[s] = static_cast<int>(comps.size());
      while (!q.empty()) {
        const int v = q.front();
        q.pop();
        members.push_back(v);
        for (int w : nb_[v])
          if (crease[w] && comp[w] < 0) {
            comp[w] = comp[s];
            q.push(w);
          }
      }
      double xmin = 1e30, xmax = -1e30;
      for (int v : members) {
        xmin = std::min(xmin, side * H_(v, 0));
        xmax = std::max(xmax, side * H_(v, 0));
      }
      const double extent = xmax - xmin;
      // The fissure spans 20..45 mm laterally, its centre 20..50 mm from the midline.
      const double cx = 0.5 * (xmin + xmax);
      if (extent > 15.0 && extent < 55.0 && cx > 15.0 && cx < 55.0 && extent > best_score) {
        best_score = extent;
        best_comp = static_cast<int>(comps.size());
      }
      comps.push_back(std::move(members));
    }
    if (best_comp < 0) {
      Note(std::string("eye corners: no palpebral fissure crease on the ") +
           (side > 0 ? "left" : "right"));
      return false;
    }
    if (const auto corners = FissureCorners(side, region, crease, cv, comps[best_comp])) {
      Set(en, corners->first, 0.7, "curvature");
      Set(ex, corners->second, 0.7, "curvature");
      return true;
    }
    int in = -1, out = -1;
    for (int v : comps[best_comp]) {
      if (in < 0 || side * H_(v, 0) < side * H_(in, 0)) in = v;
      if (out < 0 || side * H_(v, 0) > side * H_(out, 0)) out = v;
    }
    Set(en, H_.row(in).transpose(), 0.7, "curvature");
    Set(ex, H_.row(out).transpose(), 0.7, "curvature");
    return true;
  }

  // An eye whose surface is closed over the fissure (the eyeball under the lids, no hole):
  // the crease set is two rings, the foot of the lid margins around the visible eyeball and
  // the orbit's fold around the lids, which touch and join into one component, so its ends
  // are the fold's (10+ mm off). Seen from the rings' centre, the nearest crease in each
  // direction (3-degree sectors) is the margins' foot, and the nearest convex ridge beyond it
  // the margin's edge. Parabolas y(x) fitted to the edge's upper and lower halves are the lid
  // margins, and the canthi are where they meet. Empty where the fit does not make an eye.
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> FissureCorners(
      int side, const std::vector<int>& region, const std::vector<char>& crease,
      const Curvature& curv, const std::vector<int>& rings) {
    double cx = 0, cy = 0;
    for (int v : rings) cx += side * H_(v, 0), cy += H_(v, 1);
    cx /= rings.size();
    cy /= rings.size();
    constexpr int kBins = 120;  // 3 degrees
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> foot(kBins, inf), top(kBins, inf);
    auto bin_of = [&](double dx, double dy) {
      return std::min(kBins - 1,
                      static_cast<int>((std::atan2(dy, dx) + M_PI) / (2.0 * M_PI) * kBins));
    };
    for (int i : region) {
      if (!crease[i]) continue;
      const double dx = side * H_(i, 0) - cx, dy = H_(i, 1) - cy, r = std::hypot(dx, dy);
      if (r < 1.5) continue;
      const int bin = bin_of(dx, dy);
      foot[bin] = std::min(foot[bin], r);
    }
    // The margin itself: the lid's convex edge, the nearest ridge beyond the foot (within
    // 4 mm). The foot lies on the eyeball's side; its ring is narrower, and where the step
    // fades toward the canthi it closes early (parabolas fitted to it met 3-4 mm short of
    // the canthi on 100k-vertex grey synthetic faces, to the ridge 0.5-1.6 mm).
    for (int i : region) {
      if (std::isnan(curv.k1[i]) || !(curv.k1[i] > 0.12 && curv.shape_index[i] > 0.25)) continue;
      const double dx = side * H_(i, 0) - cx, dy = H_(i, 1) - cy, r = std::hypot(dx, dy);
      const int bin = bin_of(dx, dy);
      if (r > foot[bin] && r < foot[bin] + 4.0) top[bin] = std::min(top[bin], r);
    }
    std::vector<Eigen::Vector2d> upper, lower;
    for (int k = 0; k < kBins; ++k) {
      if (!std::isfinite(foot[k]) || !std::isfinite(top[k])) continue;
      const double a = -M_PI + (k + 0.5) * 2.0 * M_PI / kBins;
      const Eigen::Vector2d p(cx + top[k] * std::cos(a), cy + top[k] * std::sin(a));
      (p.y() > cy ? upper : lower).push_back(p);
    }
    // Least squares, then once more without the points 1.5+ mm off (a sector where the foot
    // faded and the ray passed on to the fold).
    auto fit = [](std::vector<Eigen::Vector2d> pts) -> std::optional<Eigen::Vector3d> {
      Eigen::Vector3d c;
      for (int round = 0; round < 2; ++round) {
        if (pts.size() < 6) return std::nullopt;
        Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
        Eigen::Vector3d r = Eigen::Vector3d::Zero();
        for (const auto& p : pts) {
          const Eigen::Vector3d f(1.0, p.x(), p.x() * p.x());
          M += f * f.transpose();
          r += f * p.y();
        }
        c = M.ldlt().solve(r);
        std::vector<Eigen::Vector2d> kept;
        for (const auto& p : pts)
          if (std::abs(c[0] + c[1] * p.x() + c[2] * p.x() * p.x() - p.y()) < 1.5) kept.push_back(p);
        pts = std::move(kept);
      }
      return c;
    };
    const auto pu = fit(upper), pl = fit(lower);
    if (!pu || !pl) return std::nullopt;
    // (pu - pl)(x) = 0: the upper margin arches over the lower, so the difference opens
    // downward and its two roots are the canthi.
    const Eigen::Vector3d d = *pu - *pl;
    const double disc = d[1] * d[1] - 4.0 * d[2] * d[0];
    if (!(d[2] < 0.0) || !(disc > 0.0)) return std::nullopt;
    const double ra = (-d[1] + std::sqrt(disc)) / (2.0 * d[2]),
                 rb = (-d[1] - std::sqrt(disc)) / (2.0 * d[2]);
    const double xin = std::min(ra, rb), xout = std::max(ra, rb);
    // An eye's width (Farkas' ex-en 26..36 mm, with a margin) about the rings' centre.
    if (!(xin < cx && cx < xout) || xout - xin < 18.0 || xout - xin > 40.0) return std::nullopt;
    auto surface_at = [&](double x) {
      const double y = (*pu)[0] + (*pu)[1] * x + (*pu)[2] * x * x;
      int best = -1;
      double bd = std::numeric_limits<double>::infinity();
      for (int i : region) {
        const double dd = std::hypot(side * H_(i, 0) - x, H_(i, 1) - y);
        if (dd < bd) bd = dd, best = i;
      }
      return Eigen::Vector3d(side * x, y, H_(best, 2));
    };
    Note(std::string("eye corners: the ") + (side > 0 ? "left" : "right") +
         " lid margins' ring around a closed eye (" + std::to_string(upper.size()) + " / " +
         std::to_string(lower.size()) + " upper / lower points)");
    return std::make_pair(surface_at(xin), surface_at(xout));
  }

  // Anthropometric plausibility (Farkas-range-based, with generous margins); a failing
  // pair is removed so that the next cue (dlib) can fill it.
  void Checks() {
    auto drop = [&](std::string_view n, const std::string& why) {
      if (Has(n)) {
        found_.erase(std::string(n));
        Note(std::string(n) + ": rejected (" + why + ")");
      }
    };
    auto pair_check = [&](std::string_view l, std::string_view r, double min_w, double max_w,
                          const char* what, double asym_share = 0.25) {
      if (!Has(l) || !Has(r)) return;
      const Eigen::Vector3d a = Get(l), b = Get(r);
      const double w = a.x() - b.x();
      const double asym = std::abs(a.x() + b.x());
      const double dy = std::abs(a.y() - b.y());
      if (w < min_w || w > max_w || asym > asym_share * w + 2.0 || dy > 0.2 * w + 3.0) {
        drop(l, what);
        drop(r, what);
      }
    };
    pair_check(kAlareL, kAlareR, 20.0, 52.0, "alar width or symmetry");
    pair_check(kEndocanthionL, kEndocanthionR, 18.0, 48.0, "intercanthal width or symmetry");
    pair_check(kExocanthionL, kExocanthionR, 65.0, 125.0, "biocular width or symmetry");
    // A mouth moved sideways as a whole is an expression, not a detection error: its corners'
    // midpoint may be further off the midline (ICT mouthLeft: 6 mm, |x_l + x_r| 12-13 mm at
    // 40 mm width, which a quarter of the width + 2 mm passed or failed by 0.3 mm depending
    // on where the frame's origin sat within a mesh edge).
    pair_check(kCheilionL, kCheilionR, 30.0, 75.0, "mouth width or symmetry", 0.4);
    if (Has(kNasion) && Has(kSubnasale)) {
      const double len = Get(kNasion).y() - Get(kSubnasale).y();
      if (len < 30.0 || len > 75.0) {
        const std::string why = "nose length " + std::to_string(len) + " mm";
        drop(kNasion, why);
        drop(kSubnasale, why);
      }
    }
  }

  const Mesh& mesh_;
  const FaceFrame& frame_;
  const DetectLandmarksOptions& opt_;
  std::vector<std::string>* notes_;
  const Priors* priors_;
  RowMatrixX3d H_;
  std::unique_ptr<PointGrid> grid_;
  Envelope prof_;
  std::optional<LoopInfo> mouth_loop_, eye_loop_l_, eye_loop_r_;
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> slit_;
  bool slit_done_ = false;
  std::vector<std::vector<int>> vf_;
  Adjacency nb_;
  RowMatrixX3d lab_;
  std::map<std::string, Candidate> found_;
};

// Multi-PIE / dlib indices of the fiducials that have a counterpart (-1: none).
int DlibIndexOf(std::string_view name) {
  if (name == kPronasale) return 30;
  if (name == kSubnasale) return 33;
  if (name == kEndocanthionR) return 39;  // subject's right eye is image-left: 36..41
  if (name == kExocanthionR) return 36;
  if (name == kEndocanthionL) return 42;
  if (name == kExocanthionL) return 45;
  if (name == kCheilionR) return 48;
  if (name == kCheilionL) return 54;
  if (name == kLabraleSuperius) return 51;
  if (name == kLabraleInferius) return 57;
  if (name == kStomion) return 62;
  return -1;
}

}  // namespace

bool DetectLandmarksOptions::Check() const {
  return mm_per_unit >= 0.0 && std::isfinite(mm_per_unit) && dlib_referee_mm > 0.0 &&
         curvature_radius_mm > 0.0 &&
         curvature_radius_mm <= 20.0 && frame.Check() && (!use_dlib || dlib.Check());
}

namespace {

using Priors = FiducialFinder::Priors;
using Candidates = std::map<std::string, Candidate>;

// dlib's 68 points on rendered views, in the head frame, as priors for the geometric cues.
// The frame's nose tip is the most protruding cap; puckered lips or a chin can beat the nose.
// Where dlib's nose (bridge 27..29 above its tip 30, both eyes above) puts the tip 12+ mm away,
// the frame is re-estimated about the most protruding vertex there. False without a face.
bool DlibPriors(const Mesh& mesh, const DetectLandmarksOptions& options, const FaceFrameOptions& fo,
                DetectLandmarksReport& rep, Priors* priors) {
  FaceFrame& frame = rep.frame;
  rep.dlib = DetectDlib68(mesh, frame, options.dlib);
  if (rep.dlib.found()) {
    auto prior = [&](int k) -> std::optional<Eigen::Vector3d> {
      if (rep.dlib.vertex[k] < 0) return std::nullopt;
      return frame.ToHead(rep.dlib.points[k]);
    };
    // The frame's nose tip is the most protruding cap; puckered lips or a chin can beat
    // the nose. Where dlib's nose (bridge 27..29 above its tip 30, both eyes above) puts
    // the tip 12+ mm away, the frame is re-estimated about the most protruding vertex there.
    const auto tip = prior(30), top = prior(27), el = prior(45), er = prior(36);
    if (tip && top && el && er && tip->norm() > 12.0 && top->y() > tip->y() + 15.0 &&
        el->y() > tip->y() + 15.0 && er->y() > tip->y() + 15.0) {
      const RowMatrixX3d H = ToHeadFrame(mesh, frame);
      int best = -1;
      for (int i = 0; i < H.rows(); ++i) {
        if ((H.row(i).head<2>() - tip->head<2>().transpose()).norm() > 8.0) continue;
        if (std::abs(H(i, 2) - tip->z()) > 15.0) continue;
        if (best < 0 || H(i, 2) > H(best, 2)) best = i;
      }
      if (best >= 0) {
        rep.notes.push_back("face frame: nose tip moved " +
                            std::to_string(H.row(best).norm()) +
                            " mm to the image cue's nose (the frame had found another cap)");
        // The axes too: the symmetry plane and the pitch were fitted about the other cap.
        frame = RefineFaceFrameAt(mesh, frame, mesh.V.row(best).transpose(), fo);
      }
    }
    for (int k = 0; k < 68; ++k) (*priors)[k] = prior(k);
    return true;
  }
  return false;
}

// Lip colour bounds the mouth corners where the geometry found none, and where the mouth's
// opening ends well inside the red lips (a scan sees into the slit only where the lips part:
// the hole is shorter than the mouth).
void MouthCornersByColour(const Mesh& mesh, const RowMatrixX3d& H, DetectLandmarksReport& rep,
                          Candidates& cands) {
  const std::string l(kCheilionL), r(kCheilionR);
  const bool have = cands.count(l) && cands.count(r);
  const bool opening = have && cands[l].cue == "boundary" && cands[r].cue == "boundary";
  if (!have || opening) {
    const auto corners = MouthCornersFromColour(mesh, H);
    const bool wider = corners && opening &&
                       corners->first.x() - cands[l].head.x() > kLipsBeyondOpeningMm &&
                       cands[r].head.x() - corners->second.x() > kLipsBeyondOpeningMm;
    if (corners && (!have || wider)) {
      if (wider) rep.notes.push_back("cheilion: the red lips reach past the mouth opening; colour taken");
      cands[l] = Candidate{corners->first, 0.6, "colour"};
      cands[r] = Candidate{corners->second, 0.6, "colour"};
    }
  }
}

void RecessedCornersFromDlib(FiducialFinder& finder, const Priors& priors, DetectLandmarksReport& rep,
                             Candidates& cands) {
  // A corner found on an opening's boundary is the fiducial only where the opening is a
  // slit in the surface. Where the lips or lids roll inward around the opening (a mesh with
  // a mouth or eye socket cut out), its boundary lies behind the visible corner: surface
  // within 4 mm sideways stands well in front of it. There dlib's point, which sees the
  // visible corner, is taken. Not for the lateral eye corner: the lids meet at the end of
  // the opening, and what stands in front of it is the lid and the orbit rim (on ICT-FaceKit
  // the boundary's lateral end is within 1.1 mm of the Multi-PIE vertex, dlib's 2-3 mm).
  for (std::string_view name : {kCheilionL, kCheilionR, kEndocanthionL, kEndocanthionR}) {
    auto it = cands.find(std::string(name));
    const int k = DlibIndexOf(name);
    if (it == cands.end() || it->second.cue != "boundary" || k < 0 || !priors[k]) continue;
    const double front = finder.RecessMm(it->second.head);
    const bool mouth = name == kCheilionL || name == kCheilionR;
    if (front > (mouth ? kMouthRecessMm : kEyeRecessMm)) {
      // The mouth: the visible ends of the lip slit (checked against dlib's corner).
      const auto& slit = finder.MouthSlitCorners();
      if (mouth && slit) {
        const Eigen::Vector3d p = name == kCheilionL ? slit->first : slit->second;
        const double d = (p - *priors[k]).norm();
        rep.notes.push_back(std::string(name) + ": the opening's boundary lies " +
                            std::to_string(front) +
                            " mm behind the surface around it (recessed); the lip slit's end " +
                            std::to_string(d) + " mm from dlib's corner");
        // dlib's corner itself is up to 12 mm off on lips pressed together (ICT-FaceKit
        // mouthShrugLower) or a smile; further, the slit is taken to be another groove.
        if (d <= 14.0) {
          it->second = Candidate{p, 0.6, "curvature"};
          continue;
        }
      }
      rep.notes.push_back(std::string(name) + ": the opening's boundary lies " +
                          std::to_string(front) +
                          " mm behind the surface around it (recessed); dlib taken");
      it->second = Candidate{*priors[k], 0.5, "dlib"};
    }
  }
}

// Fiducials no geometric cue found: dlib's point.
void MissingFromDlib(const Priors& priors, DetectLandmarksReport& rep, Candidates& cands) {
  for (std::string_view name : kLandmarkNames) {
    const int k = DlibIndexOf(name);
    if (k < 0 || !priors[k]) continue;
    const Eigen::Vector3d hp = *priors[k];
    auto it = cands.find(std::string(name));
    if (it == cands.end()) {
      cands[std::string(name)] = Candidate{hp, 0.5, "dlib"};
      rep.notes.push_back(std::string(name) + ": from dlib (no geometric cue)");
    }
  }
}

void RefereeEyeCorners(const DetectLandmarksOptions& options, const Priors& priors,
                       DetectLandmarksReport& rep, Candidates& cands) {
  // Eye corners: the colour / curvature pair of one eye against dlib's. A pair far from
  // dlib's corners has locked onto another feature (a brow) when it also sits away from
  // dlib's eye (the mean of its six contour points, robust where one corner of a closed
  // eye drifts) or is not an eye (width, tilt); then dlib's corners are taken.
  for (int side : {1, -1}) {
    const std::string en(side > 0 ? kEndocanthionL : kEndocanthionR),
        ex(side > 0 ? kExocanthionL : kExocanthionR);
    const int ken = side > 0 ? 42 : 39, kex = side > 0 ? 45 : 36;
    if (!cands.count(en) || !cands.count(ex) || !priors[ken] || !priors[kex]) continue;
    Candidate& cn = cands[en];
    Candidate& cx = cands[ex];
    if (cn.cue == "dlib" || cx.cue == "dlib") continue;
    const double dn = (cn.head - *priors[ken]).norm(), dx = (cx.head - *priors[kex]).norm();
    if (std::max(dn, dx) <= options.dlib_referee_mm) continue;
    // dlib's corners drift along the lids (on a scan's render the lateral one by 10+ mm);
    // its eye's centre does not: a pair centred on it is that eye.
    Eigen::Vector3d eye = Eigen::Vector3d::Zero();
    int n_eye = 0;
    for (int k = side > 0 ? 42 : 36, e = k + 6; k < e; ++k)
      if (priors[k]) eye += *priors[k], ++n_eye;
    const double off_eye = n_eye == 6 ? (0.5 * (cn.head + cx.head) - eye / 6.0).head<2>().norm()
                                      : kNaN;
    if (off_eye <= kEyePairFromDlibMm) {
      rep.notes.push_back(en + "/" + ex + ": dlib's corners " + std::to_string(dn) + " / " +
                          std::to_string(dx) + " mm away, but the pair is centred on its eye; kept");
      continue;
    }
    // The other eye's geometric pair, mirrored, vouches for this one (dlib's corners drift
    // by 5..10 mm on a closed eye).
    const std::string on(side > 0 ? kEndocanthionR : kEndocanthionL),
        ox(side > 0 ? kExocanthionR : kExocanthionL);
    if (cands.count(on) && cands.count(ox) && cands[on].cue != "dlib" &&
        cands[ox].cue != "dlib") {
      const Eigen::Vector3d mn(-cands[on].head.x(), cands[on].head.y(), cands[on].head.z());
      const Eigen::Vector3d mx(-cands[ox].head.x(), cands[ox].head.y(), cands[ox].head.z());
      if (std::max((cn.head - mn).norm(), (cx.head - mx).norm()) <= 4.0) {
        rep.notes.push_back(en + "/" + ex + ": dlib's corners " + std::to_string(dn) + " / " +
                            std::to_string(dx) +
                            " mm away, but the pair mirrors the other eye's; kept");
        continue;
      }
    }
    for (auto [name, k, cand] : {std::make_tuple(en, ken, &cn), std::make_tuple(ex, kex, &cx)}) {
      if (cand->cue == "boundary" || (cand->head - *priors[k]).norm() <= options.dlib_referee_mm)
        continue;
      rep.notes.push_back(name + ": geometric and dlib cues disagree by " +
                          std::to_string((cand->head - *priors[k]).norm()) + " mm; dlib taken");
      *cand = Candidate{*priors[k], 0.45, "dlib"};
    }
  }
}

// The dlib68 points fused with the fiducials: each anchor point (a fiducial's Multi-PIE
// counterpart) moves onto the fiducial where another cue than dlib found it, and the contour
// points between anchors (eyelids, lips, nostrils) move by the anchors' corrections
// interpolated along the contour, then back onto the surface. dlib's contours have the right
// shape but drift as a whole (a corner short on a smile, a lid corner in the socket).
std::array<std::optional<Eigen::Vector3d>, 68> FuseDlib68(FiducialFinder& finder, const Priors& priors,
                                                          const Candidates& cands) {
  std::array<std::optional<Eigen::Vector3d>, 68> d68;
  std::array<std::optional<Eigen::Vector3d>, 68> corr;
  // Where a fiducial and dlib's point disagree by more than kMaxFuseMm, which is right is
  // not known (the lip slit's corners were already checked against dlib's): no correction.
  // (On the coarse 468-vertex MediaPipe mask the profile's upper lip is 10 mm off.)
  constexpr double kMaxFuseMm = 8.0;
  for (std::string_view name : kLandmarkNames) {
    const int k = DlibIndexOf(name);
    const auto it = cands.find(std::string(name));
    if (k < 0 || k == 62 || !priors[k] || it == cands.end() || it->second.cue == "dlib") continue;
    const Eigen::Vector3d d = it->second.head - *priors[k];
    if (d.norm() > kMaxFuseMm && k != 48 && k != 54 && k != 51 && k != 57) continue;
    corr[k] = d;
  }
  // A lip midpoint further off than kMaxFuseMm (up to twice that) only where dlib's whole
  // mouth lags the geometry's sideways (ICT mouthLeft: dlib's upper lip 12 mm short of the
  // lips' middle): both corners corrected along x the same way as the midpoint, by 2+ mm.
  for (int k : {51, 57}) {
    if (!corr[k] || corr[k]->norm() <= kMaxFuseMm) continue;
    const double dx = corr[k]->x();
    const bool lag = corr[48] && corr[54] && corr[48]->x() * dx > 0.0 &&
                     corr[54]->x() * dx > 0.0 &&
                     std::min(std::abs(corr[48]->x()), std::abs(corr[54]->x())) > 2.0;
    if (!lag || corr[k]->norm() > 2.0 * kMaxFuseMm) corr[k].reset();
  }
  corr[60] = corr[48];  // the inner lip corners move with the outer ones
  corr[64] = corr[54];
  // (point, {anchor, weight}...): weights by position along the contour.
  const std::vector<std::pair<int, std::vector<std::pair<int, double>>>> blend = {
      {37, {{36, 2 / 3.0}, {39, 1 / 3.0}}}, {38, {{36, 1 / 3.0}, {39, 2 / 3.0}}},
      {40, {{39, 2 / 3.0}, {36, 1 / 3.0}}}, {41, {{39, 1 / 3.0}, {36, 2 / 3.0}}},
      {43, {{42, 2 / 3.0}, {45, 1 / 3.0}}}, {44, {{42, 1 / 3.0}, {45, 2 / 3.0}}},
      {46, {{45, 2 / 3.0}, {42, 1 / 3.0}}}, {47, {{45, 1 / 3.0}, {42, 2 / 3.0}}},
      {31, {{33, 1.0}}},                    {32, {{33, 1.0}}},
      {34, {{33, 1.0}}},                    {35, {{33, 1.0}}},
      {49, {{48, 2 / 3.0}, {51, 1 / 3.0}}}, {50, {{48, 1 / 3.0}, {51, 2 / 3.0}}},
      {52, {{51, 2 / 3.0}, {54, 1 / 3.0}}}, {53, {{51, 1 / 3.0}, {54, 2 / 3.0}}},
      {55, {{54, 2 / 3.0}, {57, 1 / 3.0}}}, {56, {{54, 1 / 3.0}, {57, 2 / 3.0}}},
      {58, {{57, 2 / 3.0}, {48, 1 / 3.0}}}, {59, {{57, 1 / 3.0}, {48, 2 / 3.0}}},
      {61, {{60, 0.75}, {64, 0.25}}},       {63, {{60, 0.25}, {64, 0.75}}}};
  for (int k = 0; k < 68; ++k) d68[k] = priors[k];
  for (int k = 0; k < 68; ++k)
    if (priors[k] && corr[k]) d68[k] = finder.SnapToSurface(*priors[k] + *corr[k]);
  for (const auto& [k, ws] : blend) {
    if (!priors[k] || corr[k]) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& [a, w] : ws)
      if (corr[a]) c += w * *corr[a];
    if (c.squaredNorm() > 0) d68[k] = finder.SnapToSurface(*priors[k] + c);
  }
  return d68;
}

// The fiducials (mesh positions, their nearest vertices) and, when asked, the fused dlib68 points.
std::vector<Landmark> CollectLandmarks(FiducialFinder& finder, const DetectLandmarksOptions& options,
                                       const DetectLandmarksReport& rep, const Candidates& cands,
                                       const std::array<std::optional<Eigen::Vector3d>, 68>& d68) {
  const FaceFrame& frame = rep.frame;
  std::vector<Landmark> out;
  for (std::string_view name : kLandmarkNames) {
    Landmark lm;
    lm.name = std::string(name);
    auto it = cands.find(lm.name);
    if (it != cands.end()) {
      const Eigen::Vector3d p_mesh = frame.FromHead(it->second.head);
      double d;
      const int v = finder.grid().Nearest(it->second.head, 20.0, &d);
      if (v >= 0) {
        lm.vertex = v;
        lm.position = p_mesh * frame.mm_per_unit;
        lm.confidence = it->second.confidence;
        lm.cue = it->second.cue;
      }
    }
    out.push_back(lm);
  }
  if (options.use_dlib && options.output_dlib68 && rep.dlib.found()) {
    for (int k = 0; k < 68; ++k) {
      if (rep.dlib.vertex[k] < 0) continue;
      Landmark lm;
      char buf[16];
      std::snprintf(buf, sizeof(buf), "dlib68_%02d", k);
      lm.name = buf;
      lm.vertex = rep.dlib.vertex[k];
      lm.position = rep.dlib.points[k] * frame.mm_per_unit;
      if (d68[k]) {
        lm.vertex = finder.grid().Nearest(*d68[k], 20.0);
        if (lm.vertex < 0) lm.vertex = rep.dlib.vertex[k];
        lm.position = frame.FromHead(*d68[k]) * frame.mm_per_unit;
      }
      lm.confidence = std::clamp(1.0 - rep.dlib.spread_mm[k] / 10.0, 0.05, 0.9);
      lm.cue = "dlib";
      out.push_back(lm);
    }
  }
  return out;
}

}  // namespace

std::vector<Landmark> DetectLandmarks(const Mesh& mesh, const DetectLandmarksOptions& options,
                                      DetectLandmarksReport* report) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid landmark options, DetectLandmarks; see DetectLandmarksOptions for the ranges");
  }
  ValidateMesh(mesh, "landmarks input mesh");
  DetectLandmarksReport local;
  DetectLandmarksReport& rep = report ? *report : local;
  FaceFrameOptions fo = options.frame;
  if (options.mm_per_unit > 0.0) fo.mm_per_unit = options.mm_per_unit;
  rep.frame = EstimateFaceFrame(mesh, fo);

  // The image cue first: its points are search windows for the geometric cues.
  Priors priors;
  const bool have_priors = options.use_dlib && DlibPriors(mesh, options, fo, rep, &priors);
  FiducialFinder finder(mesh, rep.frame, options, &rep.notes, have_priors ? &priors : nullptr);
  Candidates cands = finder.Run();
  if (options.use_colour && (mesh.has_colors() || mesh.has_texture()))
    MouthCornersByColour(mesh, finder.head(), rep, cands);
  std::array<std::optional<Eigen::Vector3d>, 68> d68;
  if (have_priors) {
    RecessedCornersFromDlib(finder, priors, rep, cands);
    MissingFromDlib(priors, rep, cands);
    RefereeEyeCorners(options, priors, rep, cands);
    d68 = FuseDlib68(finder, priors, cands);
    // Brows on a mesh without colour: dlib sees no brow hair on a grey render and guesses the
    // brow 5..11 mm low (ICT-FaceKit). From geometry instead, on the vertical section through
    // each brow point: the brow ridge's crest (the point furthest in front of the chord of the
    // section from the eye to 40 mm above it) and, above it, where the ridge gives way to the
    // forehead (the most concave point within 20 mm); the brow point is half way between the two,
    // on the upper half of the ridge the brow hair covers. Where colour exists the brows are seen
    // and dlib's points are kept.
    if (!mesh.has_colors() && !mesh.has_texture())
      for (int k = 17; k <= 26; ++k)
        if (d68[k])
          if (const auto b = finder.BrowFromRidge(*d68[k], priors, k <= 21 ? 36 : 42)) d68[k] = b;
  }
  return CollectLandmarks(finder, options, rep, cands, d68);
}

}  // namespace facerig

#include "landmarks/colour_cues.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace facerig {

RowMatrixX3d VertexLab(const Mesh& mesh) {
  const int nv = mesh.num_vertices();
  if (nv == 0 || (!mesh.has_colors() && !mesh.has_texture())) return RowMatrixX3d();
  cv::Mat bgr(1, nv, CV_8UC3, cv::Scalar(0, 0, 0));
  if (mesh.has_texture()) {
    std::vector<int> uv_of(nv, -1);
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (uv_of[mesh.F(f, k)] < 0) uv_of[mesh.F(f, k)] = mesh.FUV(f, k);
    const cv::Mat& tex = mesh.texture;
    for (int i = 0; i < nv; ++i) {
      if (uv_of[i] < 0 || uv_of[i] >= mesh.UV.rows()) continue;
      const double u = mesh.UV(uv_of[i], 0), v = mesh.UV(uv_of[i], 1);
      const int x = std::clamp(static_cast<int>(u * tex.cols), 0, tex.cols - 1);
      const int y = std::clamp(static_cast<int>((1.0 - v) * tex.rows), 0, tex.rows - 1);
      bgr.at<cv::Vec3b>(0, i) = tex.at<cv::Vec3b>(y, x);
    }
  } else {
    for (int i = 0; i < nv; ++i)
      bgr.at<cv::Vec3b>(0, i) = cv::Vec3b(mesh.C(i, 2), mesh.C(i, 1), mesh.C(i, 0));
  }
  cv::Mat lab;
  cv::cvtColor(bgr, lab, cv::COLOR_BGR2Lab);
  RowMatrixX3d out(nv, 3);
  for (int i = 0; i < nv; ++i) {
    const cv::Vec3b c = lab.at<cv::Vec3b>(0, i);
    out.row(i) << c[0] * 100.0 / 255.0, c[1] - 128.0, c[2] - 128.0;
  }
  return out;
}

Eigen::VectorXd VertexRedness(const Mesh& mesh) {
  const RowMatrixX3d lab = VertexLab(mesh);
  if (lab.rows() == 0) return Eigen::VectorXd();
  return lab.col(1);
}

std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> MouthCornersFromColour(
    const Mesh& mesh, const RowMatrixX3d& head) {
  const Eigen::VectorXd a = VertexRedness(mesh);
  if (a.size() == 0) return std::nullopt;
  std::vector<int> region;
  for (int i = 0; i < head.rows(); ++i) {
    const double x = head(i, 0), y = head(i, 1), z = head(i, 2);
    if (std::abs(x) < 45.0 && y < -12.0 && y > -65.0 && z > -60.0) region.push_back(i);
  }
  if (region.size() < 30) return std::nullopt;
  // Otsu threshold over a* in the region (1-unit bins).
  std::vector<double> hist(256, 0.0);
  for (int i : region) hist[std::clamp(static_cast<int>(a[i] + 128.0), 0, 255)] += 1.0;
  const double total = static_cast<double>(region.size());
  double sum_all = 0.0;
  for (int k = 0; k < 256; ++k) sum_all += k * hist[k];
  double w0 = 0.0, sum0 = 0.0, best = -1.0;
  int thr = 128;
  double m0_best = 0, m1_best = 0;
  for (int k = 0; k < 255; ++k) {
    w0 += hist[k];
    sum0 += k * hist[k];
    if (w0 <= 0 || w0 >= total) continue;
    const double m0 = sum0 / w0, m1 = (sum_all - sum0) / (total - w0);
    const double between = w0 * (total - w0) * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      thr = k;
      m0_best = m0;
      m1_best = m1;
    }
  }
  if (m1_best - m0_best < 6.0) return std::nullopt;
  // Lip vertices near the midline band define the mouth; take their lateral extremes, ignoring
  // isolated red specks (the outermost 0.5% on each side).
  std::vector<int> lips;
  for (int i : region)
    if (a[i] + 128.0 > thr) lips.push_back(i);
  if (lips.size() < 10) return std::nullopt;
  std::sort(lips.begin(), lips.end(), [&](int p, int q) { return head(p, 0) < head(q, 0); });
  const size_t skip = lips.size() / 200;
  const int r = lips[skip], l = lips[lips.size() - 1 - skip];
  return std::make_pair(Eigen::Vector3d(head.row(l).transpose()),
                        Eigen::Vector3d(head.row(r).transpose()));
}

}  // namespace facerig

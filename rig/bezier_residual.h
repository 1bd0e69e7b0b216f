// Ceres cost functors of the Bézier-triangle fit (eq. 4): the residual of one mesh vertex
// against the surface point of its barycentrics, S(a, b, c) - v, 3 residuals (mm).
// The corner control points are the features themselves (fixed), so their part is folded into
// a constant `offset` = sum_corner B_corner(a,b,c) * corner - v; the free control points enter
// with their Bernstein coefficients.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>

namespace facerig {

/// Quadratic (eq. 4): S = a^2 A + b^2 B + c^2 C + 2ab P_ab + 2bc P_bc + 2ca P_ca. The three
/// parameter blocks are the edge control points of sides (A,B), (B,C), (C,A).
struct QuadraticBezierResidual {
  QuadraticBezierResidual(const Eigen::Vector3d& barycentric, const Eigen::Vector3d& offset)
      : c0(2.0 * barycentric[0] * barycentric[1]),
        c1(2.0 * barycentric[1] * barycentric[2]),
        c2(2.0 * barycentric[2] * barycentric[0]),
        offset(offset) {}

  template <typename T>
  bool operator()(const T* p_ab, const T* p_bc, const T* p_ca, T* residual) const {
    for (int i = 0; i < 3; ++i)
      residual[i] = T(offset[i]) + T(c0) * p_ab[i] + T(c1) * p_bc[i] + T(c2) * p_ca[i];
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& barycentric,
                                     const Eigen::Vector3d& offset) {
    return new ceres::AutoDiffCostFunction<QuadraticBezierResidual, 3, 3, 3, 3>(
        new QuadraticBezierResidual(barycentric, offset));
  }

  double c0, c1, c2;
  Eigen::Vector3d offset;
};

/// Cubic: S = sum_{i+j+k=3} 3!/(i!j!k!) a^i b^j c^k P_ijk with corners fixed. Blocks: per side
/// k (corners k -> k+1) the point near corner k then the one near k+1 (6 blocks), then the
/// centre P_111.
struct CubicBezierResidual {
  CubicBezierResidual(const Eigen::Vector3d& t, const Eigen::Vector3d& offset) : offset(offset) {
    for (int k = 0; k < 3; ++k) {
      const double u = t[k], w = t[(k + 1) % 3];
      coeff[2 * k] = 3.0 * u * u * w;
      coeff[2 * k + 1] = 3.0 * u * w * w;
    }
    coeff[6] = 6.0 * t[0] * t[1] * t[2];
  }

  template <typename T>
  bool operator()(const T* p0, const T* p1, const T* p2, const T* p3, const T* p4, const T* p5,
                  const T* p6, T* residual) const {
    const T* p[7] = {p0, p1, p2, p3, p4, p5, p6};
    for (int i = 0; i < 3; ++i) {
      residual[i] = T(offset[i]);
      for (int k = 0; k < 7; ++k) residual[i] += T(coeff[k]) * p[k][i];
    }
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& barycentric,
                                     const Eigen::Vector3d& offset) {
    return new ceres::AutoDiffCostFunction<CubicBezierResidual, 3, 3, 3, 3, 3, 3, 3, 3>(
        new CubicBezierResidual(barycentric, offset));
  }

  double coeff[7];
  Eigen::Vector3d offset;
};

/// Weak prior pulling a free control point towards its position on the flat (linear) patch,
/// sqrt(weight) * (P - target): keeps control points of edges without data well defined.
struct ControlPointPrior {
  ControlPointPrior(const Eigen::Vector3d& target, double weight)
      : target(target), sqrt_weight(std::sqrt(weight)) {}

  template <typename T>
  bool operator()(const T* p, T* residual) const {
    for (int i = 0; i < 3; ++i) residual[i] = T(sqrt_weight) * (p[i] - T(target[i]));
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& target, double weight) {
    return new ceres::AutoDiffCostFunction<ControlPointPrior, 3, 3>(
        new ControlPointPrior(target, weight));
  }

  Eigen::Vector3d target;
  double sqrt_weight;
};

}  // namespace facerig

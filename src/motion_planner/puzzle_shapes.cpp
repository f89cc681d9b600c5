#include "dual_arm_htn/puzzle_shapes.h"

#include <cmath>
#include <stdexcept>

namespace dual_arm_htn {

std::vector<Eigen::Vector2d> footprint(const std::string& kind, const std::vector<double>& p) {
  std::vector<Eigen::Vector2d> poly;
  auto need = [&](size_t n) {
    if (p.size() != n)
      throw std::invalid_argument(kind + " needs " + std::to_string(n) + " numbers, got " +
                                  std::to_string(p.size()));
  };
  if (kind == "polygon") {
    if (p.size() % 2 != 0) throw std::invalid_argument("polygon needs (x, y) pairs");
    for (size_t i = 0; i + 1 < p.size(); i += 2) poly.emplace_back(p[i], p[i + 1]);
  } else if (kind == "regular") {
    need(3);
    const int n = static_cast<int>(p[0]);
    for (int i = 0; i < n; ++i) {
      const double a = p[2] * M_PI / 180.0 + 2 * M_PI * i / n;
      poly.emplace_back(p[1] * std::cos(a), p[1] * std::sin(a));
    }
  } else if (kind == "star") {
    need(3);
    const int n = static_cast<int>(p[0]);
    for (int i = 0; i < 2 * n; ++i) {
      const double a = M_PI * i / n, r = i % 2 == 0 ? p[1] : p[2];
      poly.emplace_back(r * std::cos(a), r * std::sin(a));
    }
  } else if (kind == "ellipse") {
    need(2);
    for (int i = 0; i < 48; ++i) {
      const double a = 2 * M_PI * i / 48;
      poly.emplace_back(p[0] * std::cos(a), p[1] * std::sin(a));
    }
  } else if (kind == "sector") {
    need(2);
    const double half = p[1] * M_PI / 360.0;
    poly.emplace_back(0.0, 0.0);
    for (int i = 0; i < 17; ++i) {
      const double a = -half + 2 * half * i / 16;
      poly.emplace_back(p[0] * std::cos(a), p[0] * std::sin(a));
    }
  } else {
    throw std::invalid_argument("unknown footprint kind '" + kind + "'");
  }
  if (poly.size() < 3) throw std::invalid_argument(kind + " footprint has fewer than 3 vertices");
  double area = 0, cx = 0, cy = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d &a = poly[i], &b = poly[(i + 1) % poly.size()];
    const double c = a.x() * b.y() - b.x() * a.y();
    area += c / 2;
    cx += (a.x() + b.x()) * c;
    cy += (a.y() + b.y()) * c;
  }
  if (std::abs(area) < 1e-12) throw std::invalid_argument(kind + " footprint has no area");
  const Eigen::Vector2d centre(cx / (6 * area), cy / (6 * area));
  for (auto& v : poly) v -= centre;
  return poly;
}

double footprintRadius(const std::vector<Eigen::Vector2d>& polygon) {
  double r = 0;
  for (const auto& v : polygon) r = std::max(r, v.norm());
  return r;
}

}  // namespace dual_arm_htn

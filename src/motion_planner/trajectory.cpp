#include "dual_arm_htn/trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dual_arm_htn {

TimedPath parameterize(const std::vector<Eigen::VectorXd>& waypoints, const Eigen::VectorXd& vmax,
                       const Eigen::VectorXd& amax, double step) {
  if (waypoints.empty()) throw std::invalid_argument("parameterize: no waypoints");
  if (!(step > 0.0)) throw std::invalid_argument("parameterize: step must be positive");
  // Dense points: each polyline segment cut into equal pieces of at most `step`.
  std::vector<Eigen::VectorXd> p{waypoints.front()};
  for (size_t i = 1; i < waypoints.size(); ++i) {
    const Eigen::VectorXd d = waypoints[i] - waypoints[i - 1];
    const double len = d.norm();
    if (len < 1e-12) continue;
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int k = 1; k <= n; ++k) p.push_back(waypoints[i - 1] + d * (static_cast<double>(k) / n));
  }
  TimedPath out;
  const size_t n = p.size();
  if (n == 1) {
    out.q = p;
    out.qd = out.qdd = {Eigen::VectorXd::Zero(p[0].size())};
    out.t = {0.0};
    return out;
  }
  const size_t m = n - 1;  // pieces
  std::vector<Eigen::VectorXd> u(m);
  std::vector<double> len(m), vs(m), as(m);
  for (size_t k = 0; k < m; ++k) {
    const Eigen::VectorXd d = p[k + 1] - p[k];
    len[k] = d.norm();
    u[k] = d / len[k];
    vs[k] = as[k] = 1e300;
    for (int j = 0; j < d.size(); ++j) {
      const double a = std::abs(u[k][j]);
      if (a < 1e-12) continue;
      vs[k] = std::min(vs[k], vmax[j] / a);
      as[k] = std::min(as[k], amax[j] / a);
    }
  }
  // Speed limits at the points: at rest at both ends; a corner turns the velocity by v * du within
  // about one piece's time, which costs v^2 |du_j| / l of acceleration on joint j.
  std::vector<double> v(n, 0.0);
  for (size_t k = 1; k + 1 < n; ++k) {
    double lim = std::min(vs[k - 1], vs[k]);
    const Eigen::VectorXd du = u[k] - u[k - 1];
    const double l = 0.5 * (len[k - 1] + len[k]);
    for (int j = 0; j < du.size(); ++j)
      if (std::abs(du[j]) > 1e-12) lim = std::min(lim, std::sqrt(amax[j] * l / std::abs(du[j])));
    v[k] = lim;
  }
  for (size_t k = 0; k < m; ++k)
    v[k + 1] = std::min(v[k + 1], std::sqrt(v[k] * v[k] + 2 * as[k] * len[k]));
  for (size_t k = m; k-- > 0;)
    v[k] = std::min(v[k], std::sqrt(v[k + 1] * v[k + 1] + 2 * as[k] * len[k]));
  // Time of each piece: accelerate, cruise at the piece's limit if it is reached, decelerate.
  out.t.assign(n, 0.0);
  std::vector<double> acc(m, 0.0);
  for (size_t k = 0; k < m; ++k) {
    const double a = as[k], v0 = v[k], v1 = v[k + 1], l = len[k];
    const double peak =
        std::min(vs[k], std::sqrt(std::max(0.0, a * l + 0.5 * (v0 * v0 + v1 * v1))));
    const double d_up = std::max(0.0, (peak * peak - v0 * v0) / (2 * a));
    const double d_down = std::max(0.0, (peak * peak - v1 * v1) / (2 * a));
    const double cruise = std::max(0.0, l - d_up - d_down);
    double dt = (peak - v0) / a + (peak - v1) / a + (peak > 1e-12 ? cruise / peak : 0.0);
    if (!(dt > 0.0)) dt = 2 * l / std::max(1e-9, v0 + v1);
    out.t[k + 1] = out.t[k] + dt;
    acc[k] = (v1 - v0) / dt;
  }
  out.q = p;
  out.qd.resize(n);
  out.qdd.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::VectorXd dir = k == 0   ? u[0]
                                : k == m ? u[m - 1]
                                         : Eigen::VectorXd(0.5 * (u[k - 1] + u[k]));
    out.qd[k] = v[k] * dir;
    const double sdd = k < m ? acc[k] : acc[m - 1];
    out.qdd[k] = sdd * dir;
  }
  out.duration = out.t.back();
  return out;
}

}  // namespace dual_arm_htn

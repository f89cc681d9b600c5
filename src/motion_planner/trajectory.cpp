#include "dual_arm_htn/trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dual_arm_htn {

namespace {

// The largest |velocity| / vmax and |acceleration| / amax over the joints of the cubic Hermite
// piece from (q0, v0) to (q1, v1) in time h. A cubic's acceleration is linear in time (its ends
// bound it), its velocity quadratic (its ends and its vertex).
double hermiteRatio(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, const Eigen::VectorXd& v0,
                    const Eigen::VectorXd& v1, double h, const Eigen::VectorXd& vmax,
                    const Eigen::VectorXd& amax) {
  double worst = 0.0;
  for (int j = 0; j < q0.size(); ++j) {
    const double dq = q1[j] - q0[j], m0 = v0[j] * h, m1 = v1[j] * h;
    // q(s) = q0 + b s + c s^2 + d s^3 for s in [0, 1].
    const double b = m0, c = 3 * dq - 2 * m0 - m1, d = -2 * dq + m0 + m1;
    const double acc = std::max(std::abs(2 * c), std::abs(2 * c + 6 * d)) / (h * h);
    double vel = std::max(std::abs(v0[j]), std::abs(v1[j]));
    if (std::abs(d) > 1e-15) {
      const double s = -c / (3 * d);
      if (s > 0.0 && s < 1.0) vel = std::max(vel, std::abs(b + 2 * c * s + 3 * d * s * s) / h);
    }
    worst = std::max(worst, std::max(acc / amax[j], vel / vmax[j]));
  }
  return worst;
}

// The time of a piece of length l along u from path speed v0 to v1 at constant acceleration; at
// rest at both ends, the time whose cubic (6 l |u_j| / h^2 at its ends) is within the limits.
double pieceTime(double l, const Eigen::VectorXd& u, double v0, double v1,
                 const Eigen::VectorXd& amax) {
  if (v0 + v1 > 1e-9) return 2 * l / (v0 + v1);
  double h = 1e-9;
  for (int j = 0; j < u.size(); ++j) h = std::max(h, std::sqrt(6 * l * std::abs(u[j]) / amax[j]));
  return h;
}

}  // namespace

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
  // Each piece's change of speed within its acceleration limit: forwards, then backwards.
  auto reachable = [&]() {
    for (size_t k = 0; k < m; ++k)
      v[k + 1] = std::min(v[k + 1], std::sqrt(v[k] * v[k] + 2 * as[k] * len[k]));
    for (size_t k = m; k-- > 0;)
      v[k] = std::min(v[k], std::sqrt(v[k + 1] * v[k + 1] + 2 * as[k] * len[k]));
  };
  reachable();
  // A controller follows the points with cubic Hermite pieces (positions and velocities): each
  // piece is timed as a constant acceleration of the path parameter from its start speed to its
  // end speed, which the cubic follows exactly on a straight piece (a piece that sped up and slowed
  // down inside, between two slow corners, would ask its cubic for up to 1.5 times the limit at
  // its ends). At a corner the cubic also turns the velocity, which the corner limit above bounds
  // only roughly: pieces whose cubic still exceeds a limit have their end speeds lowered (their
  // accelerations fall with the square), until every cubic is within the limits.
  out.q = p;
  out.qd.assign(n, Eigen::VectorXd::Zero(p[0].size()));
  out.qdd.assign(n, Eigen::VectorXd::Zero(p[0].size()));
  std::vector<Eigen::VectorXd> dir(n);
  for (size_t k = 0; k < n; ++k)
    dir[k] = k == 0 ? u[0] : k == m ? u[m - 1] : Eigen::VectorXd(0.5 * (u[k - 1] + u[k]));
  std::vector<double> h(m, 0.0);
  for (int round = 0; round < 100; ++round) {
    for (size_t k = 0; k < n; ++k) out.qd[k] = v[k] * dir[k];
    for (size_t k = 0; k < m; ++k) h[k] = pieceTime(len[k], u[k], v[k], v[k + 1], amax);
    std::vector<double> scale(n, 1.0);
    bool within = true;
    for (size_t k = 0; k < m; ++k) {
      const double r = hermiteRatio(p[k], p[k + 1], out.qd[k], out.qd[k + 1], h[k], vmax, amax);
      if (r <= 1.0 + 1e-9) continue;
      within = false;
      // The end that turns (a corner's averaged direction) is where the cubic needs the slack;
      // a straight piece's cubic is exact, and its speeds follow from the corners' by reachable().
      const double f = 0.999 / std::sqrt(r);
      const bool turn0 = (dir[k] - u[k]).norm() > 1e-9, turn1 = (dir[k + 1] - u[k]).norm() > 1e-9;
      if (turn0 || !turn1) scale[k] = std::min(scale[k], f);
      if (turn1 || !turn0) scale[k + 1] = std::min(scale[k + 1], f);
    }
    if (within) break;
    for (size_t k = 0; k < n; ++k) v[k] *= scale[k];
    reachable();
  }
  out.t.assign(n, 0.0);
  for (size_t k = 0; k < m; ++k) {
    out.t[k + 1] = out.t[k] + h[k];
    out.qdd[k] = ((v[k + 1] - v[k]) / h[k]) * dir[k];
  }
  out.qdd[m] = out.qdd[m - 1];
  out.duration = out.t.back();
  return out;
}

}  // namespace dual_arm_htn

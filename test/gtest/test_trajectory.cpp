// Time parameterisation: the limits on the cubic a controller follows, the rest-to-rest time on
// straight lines, and paths whose corners are rounded.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dual_arm_htn/trajectory.h"

using namespace dual_arm_htn;

namespace {

const double kLimitSlack = 1e-6;  // relative: the followed cubic's peaks over the limits

// The least time of one joint's rest-to-rest move over d (trapezoid, or triangle when short).
double trapezoid(double d, double v, double a) {
  d = std::abs(d);
  return d < v * v / a ? 2 * std::sqrt(d / a) : v / a + d / v;
}

// The rest-to-rest bound between two configurations: the slowest joint's own least time.
double restToRest(const Eigen::VectorXd& p, const Eigen::VectorXd& q, const Eigen::VectorXd& v,
                  const Eigen::VectorXd& a) {
  double t = 0.0;
  for (int j = 0; j < p.size(); ++j) t = std::max(t, trapezoid(q[j] - p[j], v[j], a[j]));
  return t;
}

// Stopping at every corner: the segments' rest-to-rest bounds added up.
double stopAtEachCorner(const std::vector<Eigen::VectorXd>& wp, const Eigen::VectorXd& v,
                        const Eigen::VectorXd& a) {
  double t = 0.0;
  for (size_t i = 1; i < wp.size(); ++i) t += restToRest(wp[i - 1], wp[i], v, a);
  return t;
}

// The peaks over the limits (largest |velocity| / vmax and |acceleration| / amax of any joint) of
// the cubic Hermite through the points' positions and velocities, sampled densely.
std::pair<double, double> followedPeaks(const TimedPath& tp, const Eigen::VectorXd& v,
                                        const Eigen::VectorXd& a) {
  double pv = 0.0, pa = 0.0;
  for (size_t k = 0; k + 1 < tp.t.size(); ++k) {
    const double h = tp.t[k + 1] - tp.t[k];
    for (int j = 0; j < v.size(); ++j) {
      const double dq = tp.q[k + 1][j] - tp.q[k][j], m0 = tp.qd[k][j] * h, m1 = tp.qd[k + 1][j] * h;
      const double c = 3 * dq - 2 * m0 - m1, d = -2 * dq + m0 + m1;
      for (int i = 0; i <= 40; ++i) {
        const double s = i / 40.0;
        pv = std::max(pv, std::abs(m0 + 2 * c * s + 3 * d * s * s) / h / v[j]);
        pa = std::max(pa, std::abs(2 * c + 6 * d * s) / (h * h) / a[j]);
      }
    }
  }
  return {pv, pa};
}

std::vector<Eigen::VectorXd> randomPath(std::mt19937& rng, int dim, int points) {
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<Eigen::VectorXd> wp;
  for (int i = 0; i < points; ++i) {
    Eigen::VectorXd q(dim);
    for (int j = 0; j < dim; ++j) q[j] = u(rng);
    wp.push_back(q);
  }
  return wp;
}

}  // namespace

TEST(Trajectory, StraightLinesTakeExactlyTheRestToRestBound) {
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(2, 1.0),
                        a = Eigen::VectorXd::Constant(2, 1.0);
  Eigen::VectorXd p0 = Eigen::VectorXd::Zero(2), p1(2), p2(2);
  p1 << 1.0, 0.0;   // 1 rad: 1 s up to 1 rad/s, 1 s down
  p2 << 0.5, 0.25;  // 0.5 rad on the slowest joint: triangular, 2 sqrt(0.5) s
  EXPECT_NEAR(parameterize({p0, p1}, v, a, 0.05, 0.5).duration, 2.0, 1e-9);
  const TimedPath tp = parameterize({p0, p2}, v, a, 0.05, 0.5);
  EXPECT_NEAR(tp.duration, 2 * std::sqrt(0.5), 1e-9);
  // Both joints arrive together (synchronised) and the path is followed exactly.
  for (size_t i = 0; i < tp.q.size(); ++i) EXPECT_NEAR(tp.q[i][1], 0.5 * tp.q[i][0], 1e-12);
  // Seven joints, long and short moves: with the WAM's equal limits (config/joint_limits.yaml)
  // the slowest joint's own bound; with limits of their own, the joints kept on the line share
  // one trapezoid of the path length, its speed and acceleration those of the most limited joint.
  std::mt19937 rng(3);
  const Eigen::VectorXd one = Eigen::VectorXd::Constant(7, 1.0);
  Eigen::VectorXd v7(7), a7(7);
  v7 << 1.0, 1.0, 0.8, 1.0, 1.2, 1.0, 0.6;
  a7 << 1.0, 0.7, 1.0, 1.0, 1.0, 2.0, 1.0;
  for (int i = 0; i < 50; ++i) {
    std::vector<Eigen::VectorXd> wp = randomPath(rng, 7, 2);
    if (i % 3 == 0) wp[1] = wp[0] + 0.05 * (wp[1] - wp[0]);
    const TimedPath line = parameterize(wp, one, one, 0.05, 0.5);
    EXPECT_NEAR(line.duration, restToRest(wp[0], wp[1], one, one), 1e-9) << i;
    auto peaks = followedPeaks(line, one, one);
    EXPECT_LE(peaks.first, 1 + kLimitSlack) << i;
    EXPECT_LE(peaks.second, 1 + kLimitSlack) << i;
    const Eigen::VectorXd d = wp[1] - wp[0];
    double vs = 1e300, as = 1e300;
    for (int j = 0; j < 7; ++j) {
      vs = std::min(vs, v7[j] * d.norm() / std::abs(d[j]));
      as = std::min(as, a7[j] * d.norm() / std::abs(d[j]));
    }
    const TimedPath own = parameterize(wp, v7, a7, 0.05, 0.5);
    EXPECT_NEAR(own.duration, trapezoid(d.norm(), vs, as), 1e-9) << i;
    EXPECT_GE(own.duration, restToRest(wp[0], wp[1], v7, a7) - 1e-9) << i;
    peaks = followedPeaks(own, v7, a7);
    EXPECT_LE(peaks.first, 1 + kLimitSlack) << i;
    EXPECT_LE(peaks.second, 1 + kLimitSlack) << i;
  }
}

TEST(Trajectory, TheFollowedCubicStaysWithinTheLimitsOnCorneredPaths) {
  std::mt19937 rng(5);
  Eigen::VectorXd v(7), a(7);
  v << 1.0, 1.0, 0.8, 1.0, 1.2, 1.0, 0.6;
  a << 1.0, 0.7, 1.0, 1.0, 1.0, 2.0, 1.0;
  for (int i = 0; i < 30; ++i) {
    const std::vector<Eigen::VectorXd> wp = randomPath(rng, 7, 3 + i % 4);
    for (double dev : {0.0, 0.05, 0.5}) {
      const TimedPath tp = parameterize(wp, v, a, 0.05, dev);
      const auto peaks = followedPeaks(tp, v, a);
      EXPECT_LE(peaks.first, 1 + kLimitSlack) << i << " deviation " << dev;
      EXPECT_LE(peaks.second, 1 + kLimitSlack) << i << " deviation " << dev;
      EXPECT_LT((tp.q.front() - wp.front()).norm(), 1e-12);
      EXPECT_LT((tp.q.back() - wp.back()).norm(), 1e-12);
      EXPECT_DOUBLE_EQ(tp.qd.front().norm(), 0.0);
      EXPECT_DOUBLE_EQ(tp.qd.back().norm(), 0.0);
      for (size_t k = 1; k < tp.t.size(); ++k) ASSERT_GT(tp.t[k], tp.t[k - 1]);
    }
  }
  // A reversal between two corners, at a coarse step.
  Eigen::VectorXd v2 = Eigen::VectorXd::Constant(2, 1.0), a2 = v2;
  std::vector<Eigen::VectorXd> wp(4, Eigen::VectorXd::Zero(2));
  wp[1] << 0.6, 0.1;
  wp[2] << 0.0, 0.25;
  wp[3] << 0.9, 0.4;
  const auto peaks = followedPeaks(parameterize(wp, v2, a2, 0.3, 0.3), v2, a2);
  EXPECT_LE(peaks.first, 1 + kLimitSlack);
  EXPECT_LE(peaks.second, 1 + kLimitSlack);
}

TEST(Trajectory, RoundedCornersAreFasterThanStopping) {
  // The corner-speed timing this replaced took within 0.1 % of stopping at every corner on such
  // paths; rounding by 0.5 rad saves a good share, and the straight line's bound stays below.
  std::mt19937 rng(7);
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(7, 1.0), a = v;
  double rounded = 0.0, stopped = 0.0;
  for (int i = 0; i < 20; ++i) {
    const std::vector<Eigen::VectorXd> wp = randomPath(rng, 7, 3 + i % 4);
    const double t = parameterize(wp, v, a, 0.05, 0.5).duration;
    const double stop = stopAtEachCorner(wp, v, a);
    EXPECT_LT(t, stop) << i;
    EXPECT_GT(t, restToRest(wp.front(), wp.back(), v, a)) << i;
    // Sharp corners: at rest at each one, exactly the segments' own bounds.
    EXPECT_NEAR(parameterize(wp, v, a, 0.05, 0.0).duration, stop, 1e-9) << i;
    rounded += t;
    stopped += stop;
  }
  EXPECT_LT(rounded, 0.9 * stopped);
}

TEST(Trajectory, TheTimingIsNearOptimalOnItsPath) {
  // A ten times finer grid finds the same time within 0.2 %: the timing has converged.
  std::mt19937 rng(9);
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(7, 1.0), a = v;
  for (int i = 0; i < 10; ++i) {
    const std::vector<Eigen::VectorXd> wp = randomPath(rng, 7, 4);
    const double t = parameterize(wp, v, a, 0.05, 0.3).duration;
    const double fine = parameterize(wp, v, a, 0.005, 0.3).duration;
    EXPECT_LE(t, fine * 1.002) << i;
    EXPECT_GE(t, fine * 0.999) << i;
  }
}

TEST(BlendedPath, ArcsAreTangentAndWithinTheirDeviation) {
  std::vector<Eigen::VectorXd> wp(3, Eigen::VectorXd::Zero(3));
  wp[1] << 1.0, 0.0, 0.0;
  wp[2] << 1.0, 1.0, 0.5;
  const double dev = 0.05, tol = 1e-4;
  const BlendedPath path(wp, {dev});
  ASSERT_TRUE(path.blended(0));
  EXPECT_FALSE(path.stops(0));
  ASSERT_EQ(path.pieces().size(), 3u);  // line, arc, line
  const BlendedPath::Piece& arc = path.pieces()[1];
  Eigen::VectorXd q, dq, ddq, q1, dq1, ddq1;
  path.eval(0, arc.s0, &q, &dq, &ddq);
  path.eval(1, arc.s0, &q1, &dq1, &ddq1);
  EXPECT_LT((q - q1).norm(), 1e-12);
  EXPECT_LT((dq - dq1).norm(), 1e-12);
  path.eval(1, arc.s0 + arc.len, &q, &dq, &ddq);
  path.eval(2, arc.s0 + arc.len, &q1, &dq1, &ddq1);
  EXPECT_LT((q - q1).norm(), 1e-12);
  EXPECT_LT((dq - dq1).norm(), 1e-12);
  EXPECT_LT((dq - (wp[2] - wp[1]).normalized()).norm(), 1e-12);
  const BlendedPath::Piece& last = path.pieces()[2];
  EXPECT_LT((last.p0 + last.len * last.dir - wp[2]).norm(), 1e-12);
  // The arc's middle is the deviation from the corner (no half segment limits it here).
  path.eval(1, arc.s0 + 0.5 * arc.len, &q, &dq, &ddq);
  EXPECT_NEAR((q - wp[1]).norm(), dev, 1e-12);
  EXPECT_NEAR(ddq.norm(), 1.0 / arc.r, 1e-9);
  // The chords between the arc's points are within tol of it.
  const std::vector<Eigen::VectorXd> pts = path.arcPoints(0, tol);
  ASSERT_GE(pts.size(), 3u);
  for (size_t k = 0; k + 1 < pts.size(); ++k) {
    const Eigen::VectorXd mid = 0.5 * (pts[k] + pts[k + 1]);
    EXPECT_LE(std::abs((mid - arc.c).norm() - arc.r), tol + 1e-12);
  }
  EXPECT_TRUE(path.arcPoints(5, tol).empty());
}

TEST(BlendedPath, SharpCornersAndReversalsStop) {
  std::vector<Eigen::VectorXd> wp(4, Eigen::VectorXd::Zero(2));
  wp[1] << 1.0, 0.0;
  wp[2] << 0.0, 0.0;  // straight back
  wp[3] << 0.0, 1.0;
  const BlendedPath path(wp, {0.3, 0.0});
  EXPECT_TRUE(path.stops(0));
  EXPECT_TRUE(path.stops(1));
  EXPECT_FALSE(path.blended(0));
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(2, 1.0);
  const TimedPath tp = parameterize(path, v, v, 0.05);
  EXPECT_NEAR(tp.duration, 3 * 2.0, 1e-9);
  for (size_t k = 0; k < tp.q.size(); ++k)
    if ((tp.q[k] - wp[1]).norm() < 1e-12 || (tp.q[k] - wp[2]).norm() < 1e-12)
      EXPECT_DOUBLE_EQ(tp.qd[k].norm(), 0.0) << k;
  // Straight on: no arc and no stop.
  std::vector<Eigen::VectorXd> on(3, Eigen::VectorXd::Zero(2));
  on[1] << 0.5, 0.5;
  on[2] << 1.0, 1.0;
  EXPECT_NEAR(parameterize(on, v, v, 0.05, 0.0).duration, 2.0, 1e-9);
}

TEST(BlendedPath, BadInputIsRefused) {
  std::vector<Eigen::VectorXd> wp(3, Eigen::VectorXd::Zero(2));
  wp[2] << 1.0, 0.0;
  EXPECT_THROW(BlendedPath(wp, {0.1}), std::invalid_argument);  // a repeated point
  EXPECT_EQ(dropRepeats(wp).size(), 2u);
  wp[1] << 0.5, 0.5;
  EXPECT_THROW(BlendedPath(wp, {}), std::invalid_argument);
  EXPECT_THROW(BlendedPath(wp, {-0.1}), std::invalid_argument);
  EXPECT_THROW(BlendedPath({}, {}), std::invalid_argument);
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(2, 1.0);
  EXPECT_THROW(parameterize(wp, v, v, 0.0, 0.1), std::invalid_argument);
  // One point: at rest, no time.
  const TimedPath one = parameterize({wp[0]}, v, v, 0.05, 0.1);
  EXPECT_EQ(one.q.size(), 1u);
  EXPECT_DOUBLE_EQ(one.duration, 0.0);
}

TEST(Staggered, EveryJointMakesItsOwnFastestMoveWithinTheLimits) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-2.0, 2.0), l(0.0, 1.0);
  for (int dim : {7, 14}) {
    const Eigen::VectorXd v = Eigen::VectorXd::Constant(dim, 1.0), a = v;
    for (int i = 0; i < 50; ++i) {
      Eigen::VectorXd p(dim), q(dim), lead(dim);
      for (int j = 0; j < dim; ++j) p[j] = u(rng), q[j] = u(rng), lead[j] = l(rng);
      if (i % 5 == 0) q[i % dim] = p[i % dim];  // a joint that stays
      const TimedPath tp = staggered(p, q, lead, v, a, 0.05);
      // The least time any path can take: the slowest joint's own rest-to-rest time.
      EXPECT_NEAR(tp.duration, restToRest(p, q, v, a), 1e-9);
      EXPECT_LT((tp.q.front() - p).norm(), 1e-12);
      EXPECT_LT((tp.q.back() - q).norm(), 1e-12);
      EXPECT_DOUBLE_EQ(tp.qd.front().norm(), 0.0);
      EXPECT_DOUBLE_EQ(tp.qd.back().norm(), 0.0);
      const auto peaks = followedPeaks(tp, v, a);
      EXPECT_LE(peaks.first, 1.0 + kLimitSlack) << dim << " " << i;
      EXPECT_LE(peaks.second, 1.0 + kLimitSlack) << dim << " " << i;
      // Every joint goes one way only: the motion stays in the box between start and goal.
      for (size_t k = 1; k < tp.q.size(); ++k) {
        EXPECT_GT(tp.t[k], tp.t[k - 1]);
        for (int j = 0; j < dim; ++j)
          EXPECT_GE((tp.q[k][j] - tp.q[k - 1][j]) * (q[j] - p[j]), -1e-12);
        EXPECT_LE((tp.q[k] - tp.q[k - 1]).cwiseAbs().maxCoeff(), 0.05 + 1e-9);
      }
    }
  }
}

TEST(Staggered, LeadsDecideWhenEachJointMoves) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(2), q(2);
  q << 3.0, 0.25;  // joint 0: 4 s (trapezoid); joint 1: 1 s (triangle)
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(2, 1.0);
  Eigen::VectorXd early(2), late(2);
  early << 0.0, 0.0;
  late << 0.0, 1.0;
  const TimedPath a = staggered(p, q, early, v, v, 0.05), b = staggered(p, q, late, v, v, 0.05);
  EXPECT_NEAR(a.duration, 4.0, 1e-12);
  EXPECT_NEAR(b.duration, 4.0, 1e-12);
  for (size_t k = 0; k < a.t.size(); ++k) {
    if (a.t[k] >= 1.0 - 1e-12) EXPECT_NEAR(a.q[k][1], 0.25, 1e-12) << a.t[k];  // done by 1 s
  }
  for (size_t k = 0; k < b.t.size(); ++k) {
    if (b.t[k] <= 3.0 + 1e-12) EXPECT_NEAR(b.q[k][1], 0.0, 1e-12) << b.t[k];  // not before 3 s
  }
  EXPECT_THROW(staggered(p, q, Eigen::VectorXd::Constant(2, 1.5), v, v, 0.05),
               std::invalid_argument);
  EXPECT_THROW(staggered(p, q, early, v, v, 0.0), std::invalid_argument);
}

TEST(Staggered, ChordPointsStayWithinTheToleranceOfTheMotion) {
  Eigen::VectorXd p(3), q(3), lead(3);
  p << 0.0, 1.0, -0.5;
  q << 2.0, -0.5, 0.3;
  lead << 0.0, 1.0, 0.5;
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(3, 1.0);
  const TimedPath tp = staggered(p, q, lead, v, v, 0.05);
  const double tol = 2.5e-4;
  const std::vector<Eigen::VectorXd> pts = chordPoints(tp, tol);
  EXPECT_LT((pts.front() - p).norm(), 1e-12);
  EXPECT_LT((pts.back() - q).norm(), 1e-12);
  // The motion sampled finely (as the cubic through the points, which is the motion) lies within
  // tol of the polyline through the chord points.
  auto distance = [&](const Eigen::VectorXd& x) {
    double best = 1e9;
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      const Eigen::VectorXd d = pts[i + 1] - pts[i];
      const double s = std::max(0.0, std::min(1.0, (x - pts[i]).dot(d) / d.squaredNorm()));
      best = std::min(best, (pts[i] + s * d - x).norm());
    }
    return best;
  };
  double worst = 0.0;
  for (size_t k = 0; k + 1 < tp.t.size(); ++k) {
    const double h = tp.t[k + 1] - tp.t[k];
    for (int i = 0; i <= 20; ++i) {
      const double s = i / 20.0;
      const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s,
                   h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
      const Eigen::VectorXd x =
          h00 * tp.q[k] + h10 * h * tp.qd[k] + h01 * tp.q[k + 1] + h11 * h * tp.qd[k + 1];
      worst = std::max(worst, distance(x));
    }
  }
  EXPECT_LE(worst, tol * (1 + 1e-6));
  EXPECT_GT(pts.size(), tp.q.size());  // the accelerating stretches are cut finer
}

TEST(Staggered, ByWayOfAViaOnlyTheJointsThatTurnBackStop) {
  Eigen::VectorXd p(3), via(3), q(3), lead = Eigen::VectorXd::Zero(3);
  p << 0.0, 0.0, 0.0;
  via << 1.0, -0.5, 0.2;  // joint 0 on its way, joint 1 turns back, joint 2 beyond its goal
  q << 2.0, 0.5, 0.1;
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(3, 1.0);
  const TimedPath tp = staggeredVia(p, via, q, lead, v, v, 0.05);
  // Joint 1: 0.5 out (triangle, 2 sqrt(0.5)) and 1.0 back (triangle, 2 s); joint 0: 3 s straight.
  EXPECT_NEAR(tp.duration,
              std::max({3.0, 2 * std::sqrt(0.5) + 2.0, 2 * std::sqrt(0.2) + 2 * std::sqrt(0.1)}),
              1e-9);
  EXPECT_LT((tp.q.back() - q).norm(), 1e-12);
  double low = 0.0, high = 0.0;
  for (const Eigen::VectorXd& x : tp.q) low = std::min(low, x[1]), high = std::max(high, x[2]);
  EXPECT_NEAR(low, -0.5, 1e-12);  // reaches the via where it turns back
  EXPECT_NEAR(high, 0.2, 1e-12);
  for (size_t k = 1; k < tp.q.size(); ++k) EXPECT_GE(tp.q[k][0], tp.q[k - 1][0] - 1e-12);
  const auto peaks = followedPeaks(tp, v, v);
  EXPECT_LE(peaks.first, 1.0 + kLimitSlack);
  EXPECT_LE(peaks.second, 1.0 + kLimitSlack);
}

TEST(Staggered, AWayOutAndBacksDurationIsKnownBeforeItIsMade) {
  // The planner orders its ways out and back by staggeredViaTime() before making any: it must be
  // the duration of the way made, whatever the lead and the limits.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0), lim(0.5, 1.5), share(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    Eigen::VectorXd p(7), via(7), q(7), lead(7), v(7), a(7);
    for (int j = 0; j < 7; ++j) {
      p[j] = u(rng), via[j] = u(rng), q[j] = u(rng), lead[j] = share(rng);
      v[j] = lim(rng), a[j] = lim(rng);
    }
    EXPECT_NEAR(staggeredViaTime(p, via, q, v, a),
                staggeredVia(p, via, q, lead, v, a, 0.05).duration, 1e-12)
        << i;
  }
  EXPECT_THROW(
      staggeredViaTime(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(2),
                       Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(2)),
      std::invalid_argument);
}

#include "dual_arm_htn/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dual_arm_htn {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Turns smaller than this (rad) are taken as straight on; larger than pi minus it, as reversals.
constexpr double kStraightOn = 1e-7, kReversal = 1e-6;
// The largest turn (rad) between two grid points on an arc.
constexpr double kArcStep = 0.05;

// The largest |velocity| / vmax and |acceleration| / amax over the joints of the cubic Hermite
// piece from (q0, v0) to (q1, v1) in time h. A cubic's acceleration is linear in time (its ends
// bound it), its velocity quadratic (its ends and its vertex).
void hermiteRatios(const Eigen::VectorXd& q0, const Eigen::VectorXd& q1, const Eigen::VectorXd& v0,
                   const Eigen::VectorXd& v1, double h, const Eigen::VectorXd& vmax,
                   const Eigen::VectorXd& amax, double* rv, double* ra) {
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
    *rv = std::max(*rv, vel / vmax[j]);
    *ra = std::max(*ra, acc / amax[j]);
  }
}

// The largest squared path speed the velocity limits allow along tangent dq.
double speedLimit(const Eigen::VectorXd& dq, const Eigen::VectorXd& vmax) {
  double x = kInf;
  for (int j = 0; j < dq.size(); ++j)
    if (std::abs(dq[j]) > 1e-12) x = std::min(x, std::pow(vmax[j] / std::abs(dq[j]), 2));
  return x;
}

// The path accelerations u that keep every joint's acceleration dq u + ddq x within amax at
// squared path speed x: [lo, hi], or false when there is none.
bool accelerationRange(const Eigen::VectorXd& dq, const Eigen::VectorXd& ddq, double x,
                       const Eigen::VectorXd& amax, double* lo, double* hi) {
  *lo = -kInf;
  *hi = kInf;
  for (int j = 0; j < dq.size(); ++j) {
    if (std::abs(dq[j]) < 1e-12) {
      if (std::abs(ddq[j]) * x > amax[j] * (1 + 1e-12)) return false;
      continue;
    }
    const double b1 = (-amax[j] - ddq[j] * x) / dq[j], b2 = (amax[j] - ddq[j] * x) / dq[j];
    *lo = std::max(*lo, std::min(b1, b2));
    *hi = std::min(*hi, std::max(b1, b2));
  }
  return *lo <= *hi;
}

Eigen::VectorXd unit(const Eigen::VectorXd& v) { return v / v.norm(); }

}  // namespace

std::vector<Eigen::VectorXd> dropRepeats(const std::vector<Eigen::VectorXd>& waypoints) {
  std::vector<Eigen::VectorXd> out;
  for (const Eigen::VectorXd& w : waypoints)
    if (out.empty() || (w - out.back()).norm() >= 1e-12) out.push_back(w);
  return out;
}

BlendedPath::BlendedPath(const std::vector<Eigen::VectorXd>& w,
                         const std::vector<double>& deviation) {
  if (w.empty()) throw std::invalid_argument("BlendedPath: no waypoints");
  const size_t n = w.size(), inner = n >= 2 ? n - 2 : 0;
  if (deviation.size() != inner)
    throw std::invalid_argument("BlendedPath: expected one deviation per interior waypoint");
  for (size_t i = 1; i < n; ++i)
    if ((w[i] - w[i - 1]).norm() < 1e-12)
      throw std::invalid_argument("BlendedPath: repeated waypoint (drop repeats first)");
  for (double d : deviation)
    if (!(d >= 0.0)) throw std::invalid_argument("BlendedPath: a deviation is negative");
  start_ = w[0];
  dim_ = static_cast<int>(w[0].size());
  arc_of_.assign(inner, -1);
  stop_.assign(inner, false);
  // Each corner's tangent length (how far its arc reaches along both segments) and its turn.
  std::vector<double> reach(n, 0.0), turn(n, 0.0);
  for (size_t i = 1; i + 1 < n; ++i) {
    const Eigen::VectorXd y1 = unit(w[i] - w[i - 1]), y2 = unit(w[i + 1] - w[i]);
    const double cosine = y1.dot(y2), a = std::atan2((y2 - cosine * y1).norm(), cosine);
    turn[i] = a;
    if (a <= kStraightOn) continue;  // straight on: no arc, no stop
    if (a >= M_PI - kReversal || deviation[i - 1] <= 0.0) {
      stop_[i - 1] = true;
      continue;
    }
    // The arc of tangent length l deviates l (1 - cos(a/2)) / sin(a/2) = l tan(a/4) from it.
    reach[i] = std::min({0.5 * (w[i] - w[i - 1]).norm(), 0.5 * (w[i + 1] - w[i]).norm(),
                         deviation[i - 1] / std::tan(0.25 * a)});
  }
  double s = 0.0;
  bool stop_next = false;
  for (size_t i = 1; i < n; ++i) {
    const Eigen::VectorXd d = unit(w[i] - w[i - 1]);
    const double len = (w[i] - w[i - 1]).norm() - reach[i - 1] - reach[i];
    if (len > 1e-12) {
      Piece p;
      p.s0 = s;
      p.len = len;
      p.p0 = w[i - 1] + reach[i - 1] * d;
      p.dir = d;
      p.stop = stop_next;
      stop_next = false;
      pieces_.push_back(p);
      s += len;
    }
    if (i + 1 < n && stop_[i - 1]) stop_next = true;
    if (i + 1 == n || reach[i] <= 0.0) continue;
    // The arc: tangent to d at w[i] - reach d, turning towards the next segment.
    const Eigen::VectorXd y2 = unit(w[i + 1] - w[i]);
    Piece p;
    p.arc = true;
    p.s0 = s;
    p.r = reach[i] / std::tan(0.5 * turn[i]);
    p.len = turn[i] * p.r;
    p.y = d;
    p.x = -unit(y2 - d.dot(y2) * d);  // from the centre to the arc's start
    p.c = w[i] - reach[i] * d - p.r * p.x;
    p.stop = stop_next;
    stop_next = false;
    arc_of_[i - 1] = static_cast<int>(pieces_.size());
    pieces_.push_back(p);
    s += p.len;
  }
  length_ = s;
}

void BlendedPath::eval(size_t k, double s, Eigen::VectorXd* q, Eigen::VectorXd* dq,
                       Eigen::VectorXd* ddq) const {
  const Piece& p = pieces_[k];
  const double l = s - p.s0;
  if (!p.arc) {
    *q = p.p0 + l * p.dir;
    *dq = p.dir;
    *ddq = Eigen::VectorXd::Zero(dim_);
    return;
  }
  const double th = l / p.r, c = std::cos(th), sn = std::sin(th);
  *q = p.c + p.r * (c * p.x + sn * p.y);
  *dq = -sn * p.x + c * p.y;
  *ddq = -(c * p.x + sn * p.y) / p.r;
}

std::vector<Eigen::VectorXd> BlendedPath::arcPoints(size_t c, double tol) const {
  std::vector<Eigen::VectorXd> out;
  if (c >= arc_of_.size() || arc_of_[c] < 0) return out;
  const size_t k = static_cast<size_t>(arc_of_[c]);
  const Piece& p = pieces_[k];
  const double turn = p.len / p.r;
  // A chord over angle t is at most r (1 - cos(t / 2)) from its arc.
  const double t = tol >= p.r ? turn : 2 * std::acos(1.0 - tol / p.r);
  const int m = std::max(1, static_cast<int>(std::ceil(turn / t)));
  Eigen::VectorXd q, dq, ddq;
  for (int i = 0; i <= m; ++i) {
    eval(k, p.s0 + p.len * i / m, &q, &dq, &ddq);
    out.push_back(q);
  }
  return out;
}

TimedPath parameterize(const BlendedPath& path, const Eigen::VectorXd& vmax,
                       const Eigen::VectorXd& amax, double step) {
  if (!(step > 0.0)) throw std::invalid_argument("parameterize: step must be positive");
  TimedPath out;
  const auto& pieces = path.pieces();
  const int dim = path.dim();
  if (pieces.empty()) {
    out.q = {path.start()};
    out.qd = out.qdd = {Eigen::VectorXd::Zero(dim)};
    out.t = {0.0};
    return out;
  }
  // The grid: each piece cut into equal intervals of at most step / 5; interval i runs from
  // s[i] to s[i + 1] on piece gp[i].
  const double ds = step / 5;
  std::vector<double> s;
  std::vector<size_t> gp;
  for (size_t k = 0; k < pieces.size(); ++k) {
    // On an arc also at most kArcStep of its turn apart, so that the cubic through the points
    // follows the circle (its acceleration within a fraction of a percent).
    const double h = pieces[k].arc ? std::min(ds, kArcStep * pieces[k].r) : ds;
    const int m = std::max(1, static_cast<int>(std::ceil(pieces[k].len / h - 1e-9)));
    for (int j = 0; j < m; ++j) {
      s.push_back(pieces[k].s0 + pieces[k].len * j / m);
      gp.push_back(k);
    }
  }
  s.push_back(path.length());
  const size_t n = s.size() - 1;  // intervals
  Eigen::VectorXd q, dq, ddq;
  // The largest squared speed at each point: the velocity limits (on both pieces at a piece's
  // start), 0 at a sharp corner and at the ends.
  std::vector<double> xmax(n + 1, 0.0), kmax(n + 1, 0.0), x(n + 1, 0.0);
  for (size_t i = 1; i < n; ++i) {
    path.eval(gp[i], s[i], &q, &dq, &ddq);
    xmax[i] = speedLimit(dq, vmax);
    path.eval(gp[i - 1], s[i], &q, &dq, &ddq);
    xmax[i] = std::min(xmax[i], speedLimit(dq, vmax));
    if (gp[i] != gp[i - 1] && pieces[gp[i]].stop) xmax[i] = 0.0;
  }
  // Interval i's constant path acceleration u from squared speed x at its start: every joint's
  // acceleration dq u + ddq x within its limit at both ends (the end's x being x + 2 u len), and
  // the end's squared speed in [0, xend]. The range of u, empty when lo > hi.
  std::vector<Eigen::VectorXd> dq0(n), ddq0(n), dq1(n), ddq1(n);
  for (size_t i = 0; i < n; ++i) {
    path.eval(gp[i], s[i], &q, &dq0[i], &ddq0[i]);
    path.eval(gp[i], s[i + 1], &q, &dq1[i], &ddq1[i]);
  }
  auto range = [&](size_t i, double xi, double xend, double* lo, double* hi) {
    const double len = s[i + 1] - s[i];
    *lo = -xi / (2 * len);
    *hi = (xend - xi) / (2 * len);
    auto bound = [&](double c, double l, double u) {
      if (std::abs(c) < 1e-12) {
        if (l > 0.0 || u < 0.0) *lo = kInf;  // no u helps
        return;
      }
      *lo = std::max(*lo, std::min(l / c, u / c));
      *hi = std::min(*hi, std::max(l / c, u / c));
    };
    for (int j = 0; j < dim; ++j) {
      bound(dq0[i][j], -amax[j] - ddq0[i][j] * xi, amax[j] - ddq0[i][j] * xi);
      bound(dq1[i][j] + 2 * len * ddq1[i][j], -amax[j] - ddq1[i][j] * xi,
            amax[j] - ddq1[i][j] * xi);
    }
    return *lo <= *hi;
  };
  // Backwards: the largest squared speed at each point from which the end can still be reached
  // at rest within the limits (the speeds are an interval from 0: x = 0, u = 0 always works).
  for (size_t i = n; i-- > 0;) {
    double lo, hi;
    if (range(i, xmax[i], kmax[i + 1], &lo, &hi)) {
      kmax[i] = xmax[i];
      continue;
    }
    double a = 0.0, b = std::isfinite(xmax[i]) ? xmax[i] : 1e6;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (a + b);
      (range(i, mid, kmax[i + 1], &lo, &hi) ? a : b) = mid;
    }
    kmax[i] = a;
  }
  // Forwards: the largest acceleration that keeps the next point within reach of the end.
  for (size_t i = 0; i < n; ++i) {
    double lo, hi;
    range(i, x[i], kmax[i + 1], &lo, &hi);
    const double len = s[i + 1] - s[i];
    x[i + 1] = std::max(0.0, std::min(kmax[i + 1], x[i] + 2 * std::max(hi, lo) * len));
  }
  // Knots: between two, the path acceleration is constant. On a straight piece an interval
  // speeds up to its peak, cruises at the velocity limit and slows down inside, exactly.
  struct Knot {
    double s, x;
    size_t piece;
    bool keep;
  };
  std::vector<Knot> kn;
  for (size_t i = 0; i < n; ++i) {
    kn.push_back({s[i], x[i], gp[i], i == 0 || gp[i] != gp[i - 1] || pieces[gp[i]].arc});
    const BlendedPath::Piece& p = pieces[gp[i]];
    if (p.arc) continue;
    const double len = s[i + 1] - s[i];
    double as = kInf;
    for (int j = 0; j < dim; ++j)
      if (std::abs(p.dir[j]) > 1e-12) as = std::min(as, amax[j] / std::abs(p.dir[j]));
    const double peak = std::min(speedLimit(p.dir, vmax), 0.5 * (x[i] + x[i + 1]) + as * len);
    const double up = std::max(0.0, (peak - x[i]) / (2 * as)),
                 down = std::max(0.0, (peak - x[i + 1]) / (2 * as)), tiny = 1e-12 * (1 + len);
    if (up > tiny && up < len - tiny) kn.push_back({s[i] + up, peak, gp[i], false});
    if (down > tiny && down < len - tiny && len - up - down > tiny)
      kn.push_back({s[i + 1] - down, peak, gp[i], false});
  }
  kn.push_back({s[n], 0.0, gp[n - 1], true});
  const size_t m = kn.size() - 1;
  std::vector<double> u(m), dt(m);
  double amin = kInf;
  for (int j = 0; j < dim; ++j) amin = std::min(amin, amax[j]);
  for (size_t k = 0; k < m; ++k) {
    const double len = kn[k + 1].s - kn[k].s, v = std::sqrt(kn[k].x) + std::sqrt(kn[k + 1].x);
    u[k] = (kn[k + 1].x - kn[k].x) / (2 * len);
    dt[k] = v > 1e-12 ? 2 * len / v : 2 * std::sqrt(len / amin);
  }
  // The points sent: where the acceleration changes, and at most `step` apart.
  double last = 0.0;
  for (size_t k = 1; k < m; ++k) {
    if (std::abs(u[k] - u[k - 1]) > 1e-9 * (1 + std::abs(u[k]))) kn[k].keep = true;
    if (kn[k + 1].s - last > step + 1e-12) kn[k].keep = true;
    if (kn[k].keep) last = kn[k].s;
  }
  double t = 0.0;
  for (size_t k = 0; k <= m; ++k) {
    if (kn[k].keep) {
      const double uk = u[std::min(k, m - 1)];
      path.eval(kn[k].piece, kn[k].s, &q, &dq, &ddq);
      out.q.push_back(q);
      out.qd.push_back(std::sqrt(kn[k].x) * dq);
      out.qdd.push_back(uk * dq + kn[k].x * ddq);
      out.t.push_back(t);
    }
    if (k < m) t += dt[k];
  }
  out.qd.back().setZero();
  // The cubic a controller follows through the points: stretch the whole timing until it is
  // within the limits (exact on straight pieces; on arcs the grid's points bound it closely).
  double rv = 0.0, ra = 0.0;
  for (size_t k = 0; k + 1 < out.t.size(); ++k)
    hermiteRatios(out.q[k], out.q[k + 1], out.qd[k], out.qd[k + 1], out.t[k + 1] - out.t[k], vmax,
                  amax, &rv, &ra);
  const double stretch = std::max({1.0, rv, std::sqrt(ra)});
  if (stretch > 1.0 + 1e-9) {
    for (size_t k = 0; k < out.t.size(); ++k) {
      out.t[k] *= stretch;
      out.qd[k] /= stretch;
      out.qdd[k] /= stretch * stretch;
    }
  }
  out.duration = out.t.back();
  return out;
}

TimedPath parameterize(const std::vector<Eigen::VectorXd>& waypoints, const Eigen::VectorXd& vmax,
                       const Eigen::VectorXd& amax, double step, double deviation) {
  if (waypoints.empty()) throw std::invalid_argument("parameterize: no waypoints");
  const std::vector<Eigen::VectorXd> w = dropRepeats(waypoints);
  const std::vector<double> dev(w.size() >= 2 ? w.size() - 2 : 0, deviation);
  return parameterize(BlendedPath(w, dev), vmax, amax, step);
}

double restToRestTime(double distance, double vmax, double amax) {
  const double d = std::abs(distance);
  return d >= vmax * vmax / amax ? d / vmax + vmax / amax : 2 * std::sqrt(d / amax);
}

namespace {

// One rest-to-rest move of one joint: from `from` to `to` starting at `t0`, `dur` long, speeding up
// (and slowing down) for `ramp` at the joint's acceleration limit.
struct Leg {
  double t0, from, to, dur, ramp;
};

Leg legOf(double from, double to, double vmax, double amax) {
  const double d = std::abs(to - from);
  return {0.0, from, to, restToRestTime(d, vmax, amax), std::min(vmax / amax, std::sqrt(d / amax))};
}

// Joint positions, velocities and accelerations (those of the interval after t) of legs.
void legState(const std::vector<Leg>& legs, double rest, double amax, double t, double* q,
              double* v, double* a) {
  *q = rest, *v = 0.0, *a = 0.0;
  for (const Leg& l : legs) {
    const double u = t - l.t0, d = std::abs(l.to - l.from), sign = l.to >= l.from ? 1.0 : -1.0;
    if (u < 0.0) break;  // legs in time order: this one has not started
    double x = d, vel = 0.0, acc = 0.0;
    const double peak = amax * l.ramp;
    if (d <= 0.0 || u >= l.dur) {
      x = d;
    } else if (u < l.ramp) {
      x = 0.5 * amax * u * u, vel = amax * u, acc = amax;
    } else if (u < l.dur - l.ramp) {
      x = 0.5 * amax * l.ramp * l.ramp + peak * (u - l.ramp), vel = peak;
    } else {
      const double w = l.dur - u;
      x = d - 0.5 * amax * w * w, vel = amax * w, acc = -amax;
    }
    *q = l.from + sign * x, *v = sign * vel, *a = sign * acc;
    if (u < l.dur) break;
  }
}

// The motion of legs per joint: points wherever a joint's acceleration changes and at most
// `step` rad of any joint apart; the whole lasts `total`.
TimedPath timeLegs(const std::vector<std::vector<Leg>>& legs, const Eigen::VectorXd& start,
                   const Eigen::VectorXd& goal, const Eigen::VectorXd& vmax,
                   const Eigen::VectorXd& amax, double step, double total) {
  const int dim = static_cast<int>(start.size());
  std::vector<double> knots{0.0, total};
  for (const auto& joint : legs)
    for (const Leg& l : joint)
      for (double k : {l.t0, l.t0 + l.ramp, l.t0 + l.dur - l.ramp, l.t0 + l.dur})
        knots.push_back(std::max(0.0, std::min(total, k)));
  std::sort(knots.begin(), knots.end());
  const double vfast = vmax.maxCoeff();
  TimedPath out;
  auto put = [&](double t) {
    Eigen::VectorXd q(dim), v(dim), a(dim);
    for (int j = 0; j < dim; ++j) legState(legs[j], start[j], amax[j], t, &q[j], &v[j], &a[j]);
    out.q.push_back(q);
    out.qd.push_back(v);
    out.qdd.push_back(a);
    out.t.push_back(t);
  };
  put(0.0);
  for (size_t k = 1; k < knots.size(); ++k) {
    const double t0 = out.t.back(), h = knots[k] - t0;
    if (h <= 1e-9) continue;
    const int n = std::max(1, static_cast<int>(std::ceil(h * vfast / step - 1e-9)));
    for (int i = 1; i <= n; ++i) put(i == n ? knots[k] : t0 + h * i / n);
  }
  out.q.back() = goal;  // exact, as asked
  out.qd.back().setZero();
  out.qdd.back().setZero();
  out.duration = out.t.back();
  return out;
}

void checkStaggered(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                    const Eigen::VectorXd& lead, const Eigen::VectorXd& vmax,
                    const Eigen::VectorXd& amax, double step) {
  const int dim = static_cast<int>(start.size());
  if (goal.size() != dim || lead.size() != dim || vmax.size() != dim || amax.size() != dim)
    throw std::invalid_argument("staggered: sizes differ");
  if (!(step > 0.0)) throw std::invalid_argument("staggered: step must be positive");
  for (int j = 0; j < dim; ++j)
    if (!(lead[j] >= 0.0 && lead[j] <= 1.0))
      throw std::invalid_argument("staggered: a lead is outside [0, 1]");
}

}  // namespace

TimedPath staggered(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                    const Eigen::VectorXd& lead, const Eigen::VectorXd& vmax,
                    const Eigen::VectorXd& amax, double step) {
  checkStaggered(start, goal, lead, vmax, amax, step);
  const int dim = static_cast<int>(start.size());
  std::vector<std::vector<Leg>> legs(dim);
  double total = 0.0;
  for (int j = 0; j < dim; ++j) {
    legs[j] = {legOf(start[j], goal[j], vmax[j], amax[j])};
    total = std::max(total, legs[j][0].dur);
  }
  for (int j = 0; j < dim; ++j) legs[j][0].t0 = lead[j] * (total - legs[j][0].dur);
  return timeLegs(legs, start, goal, vmax, amax, step, total);
}

namespace {

// Whether joint j turns back at the via point (it stops there), so it makes two moves.
bool turnsAt(const Eigen::VectorXd& start, const Eigen::VectorXd& via, const Eigen::VectorXd& goal,
             int j) {
  return (via[j] - start[j]) * (goal[j] - via[j]) < 0.0;
}

}  // namespace

double staggeredViaTime(const Eigen::VectorXd& start, const Eigen::VectorXd& via,
                        const Eigen::VectorXd& goal, const Eigen::VectorXd& vmax,
                        const Eigen::VectorXd& amax) {
  const int dim = static_cast<int>(start.size());
  if (via.size() != dim || goal.size() != dim || vmax.size() != dim || amax.size() != dim)
    throw std::invalid_argument("staggeredViaTime: sizes differ");
  double total = 0.0;
  for (int j = 0; j < dim; ++j) {
    const double t = turnsAt(start, via, goal, j)
                         ? restToRestTime(via[j] - start[j], vmax[j], amax[j]) +
                               restToRestTime(goal[j] - via[j], vmax[j], amax[j])
                         : restToRestTime(goal[j] - start[j], vmax[j], amax[j]);
    total = std::max(total, t);
  }
  return total;
}

TimedPath staggeredVia(const Eigen::VectorXd& start, const Eigen::VectorXd& via,
                       const Eigen::VectorXd& goal, const Eigen::VectorXd& lead,
                       const Eigen::VectorXd& vmax, const Eigen::VectorXd& amax, double step) {
  checkStaggered(start, goal, lead, vmax, amax, step);
  const int dim = static_cast<int>(start.size());
  if (via.size() != dim) throw std::invalid_argument("staggered: sizes differ");
  std::vector<std::vector<Leg>> legs(dim);
  double total = 0.0;
  for (int j = 0; j < dim; ++j) {
    // A joint for which the via is on its way goes straight; one that turns back there stops.
    if (turnsAt(start, via, goal, j))
      legs[j] = {legOf(start[j], via[j], vmax[j], amax[j]),
                 legOf(via[j], goal[j], vmax[j], amax[j])};
    else
      legs[j] = {legOf(start[j], goal[j], vmax[j], amax[j])};
    double d = 0.0;
    for (const Leg& l : legs[j]) d += l.dur;
    total = std::max(total, d);
  }
  for (int j = 0; j < dim; ++j) {
    if (legs[j].size() == 2) {  // out at once, back as late as it can: the longest time away
      legs[j][1].t0 = total - legs[j][1].dur;
    } else {
      legs[j][0].t0 = lead[j] * (total - legs[j][0].dur);
    }
  }
  return timeLegs(legs, start, goal, vmax, amax, step, total);
}

std::vector<Eigen::VectorXd> chordPoints(const TimedPath& path, double tol) {
  std::vector<Eigen::VectorXd> out;
  if (path.q.empty()) return out;
  out.push_back(path.q.front());
  for (size_t k = 0; k + 1 < path.q.size(); ++k) {
    const double h = path.t[k + 1] - path.t[k];
    if (h <= 0.0) continue;
    // q(s) = q_k + qd_k s + a s^2 / 2: a chord over time d is at most |a| d^2 / 8 from it.
    const Eigen::VectorXd a = (path.qd[k + 1] - path.qd[k]) / h;
    const double an = a.norm();
    const int n =
        an > 0.0 ? std::max(1, static_cast<int>(std::ceil(h / std::sqrt(8 * tol / an)))) : 1;
    for (int i = 1; i < n; ++i) {
      const double s = h * i / n;
      out.push_back(path.q[k] + path.qd[k] * s + 0.5 * s * s * a);
    }
    out.push_back(path.q[k + 1]);
  }
  return out;
}

}  // namespace dual_arm_htn

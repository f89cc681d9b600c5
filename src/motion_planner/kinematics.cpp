#include "dual_arm_htn/kinematics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <stdexcept>

namespace dual_arm_htn {

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Rotation by angle t about the axis (w, through r), as a rigid transform.
Eigen::Isometry3d screw(const Eigen::Vector3d& w, const Eigen::Vector3d& r, double t) {
  Eigen::Isometry3d e = Eigen::Isometry3d::Identity();
  e.linear() = Eigen::AngleAxisd(t, w).toRotationMatrix();
  e.translation() = r - e.linear() * r;
  return e;
}

// Paden-Kahan subproblem 1: the angle rotating p to q about (w, r).
double pk1(const Eigen::Vector3d& w, const Eigen::Vector3d& r, const Eigen::Vector3d& p,
           const Eigen::Vector3d& q) {
  Eigen::Vector3d u = p - r, v = q - r;
  u -= w * w.dot(u);
  v -= w * w.dot(v);
  return std::atan2(w.dot(u.cross(v)), u.dot(v));
}

// Paden-Kahan subproblem 2: exp(w1 t1) exp(w2 t2) p = q, axes meeting at r; 0..2 solutions.
int pk2(const Eigen::Vector3d& w1, const Eigen::Vector3d& w2, const Eigen::Vector3d& r,
        const Eigen::Vector3d& p, const Eigen::Vector3d& q, double t1[2], double t2[2]) {
  const Eigen::Vector3d u = p - r, v = q - r;
  const double c = w1.dot(w2), den = c * c - 1.0;
  const double a = (c * w2.dot(u) - w1.dot(v)) / den;
  const double b = (c * w1.dot(v) - w2.dot(u)) / den;
  const Eigen::Vector3d x = w1.cross(w2);
  double g2 = (u.squaredNorm() - a * a - b * b - 2 * a * b * c) / x.squaredNorm();
  if (g2 < -1e-9) return 0;
  const double g = std::sqrt(std::max(0.0, g2));
  const int n = g > 1e-12 ? 2 : 1;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d z = a * w1 + b * w2 + (i == 0 ? g : -g) * x + r;
    t2[i] = pk1(w2, r, p, z);
    t1[i] = pk1(w1, r, z, q);
  }
  return n;
}

// Paden-Kahan subproblem 3: |exp(w t) p - q| = d about (w, r); 0..2 solutions.
int pk3(const Eigen::Vector3d& w, const Eigen::Vector3d& r, const Eigen::Vector3d& p,
        const Eigen::Vector3d& q, double d, double t[2]) {
  Eigen::Vector3d u = p - r, v = q - r;
  const double dz = w.dot(p - q);
  u -= w * w.dot(u);
  v -= w * w.dot(v);
  const double t0 = std::atan2(w.dot(u.cross(v)), u.dot(v));
  const double dp2 = d * d - dz * dz;
  const double nu = u.norm(), nv = v.norm();
  if (nu < 1e-12 || nv < 1e-12) return 0;
  double ca = (nu * nu + nv * nv - dp2) / (2 * nu * nv);
  // The fully stretched elbow is a double root: allow for the URDF's rounding (polished later).
  if (ca > 1.0 + 1e-5 || ca < -1.0 - 1e-5) return 0;
  ca = std::max(-1.0, std::min(1.0, ca));
  const double a = std::acos(ca);
  t[0] = t0 - a;
  t[1] = t0 + a;
  return a > 1e-12 ? 2 : 1;
}

// Point nearest (least squares) to three lines (w_i, r_i); residual = largest distance to a line.
Eigen::Vector3d meet(const Eigen::Vector3d* w, const Eigen::Vector3d* r, double* residual) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - w[i] * w[i].transpose();
    a += p;
    b += p * r[i];
  }
  const Eigen::Vector3d x = a.ldlt().solve(b);
  *residual = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d d = (x - r[i]) - w[i] * w[i].dot(x - r[i]);
    *residual = std::max(*residual, d.norm());
  }
  return x;
}

Eigen::Isometry3d toEigen(const KDL::Frame& f) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    t.translation()[i] = f.p[i];
    for (int j = 0; j < 3; ++j) t.linear()(i, j) = f.M(i, j);
  }
  return t;
}

KDL::Frame toKdl(const Eigen::Isometry3d& t) {
  const Eigen::Matrix3d& m = t.linear();
  return KDL::Frame(KDL::Rotation(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0),
                                  m(2, 1), m(2, 2)),
                    KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()));
}

}  // namespace

ArmKinematics::ArmKinematics(const RobotModel& model, int arm, const std::string& base,
                             const std::string& tip)
    : arm_(arm) {
  const int ib = model.linkIndex(base), it = model.linkIndex(tip);
  if (ib < 0) throw std::runtime_error("base link '" + base + "' is not in the URDF");
  if (it < 0) throw std::runtime_error("tip link '" + tip + "' is not in the URDF");
  if (model.links()[ib].arm >= 0)
    throw std::runtime_error("base link '" + base + "' is moved by an arm joint");
  KDL::Tree tree;
  if (!kdl_parser::treeFromString(model.urdf(), tree))
    throw std::runtime_error("kdl_parser could not read the URDF");
  if (!tree.getChain(base, tip, chain_))
    throw std::runtime_error("no KDL chain from '" + base + "' to '" + tip + "'");
  // The chain must hold exactly this arm's seven joints, in order.
  std::vector<std::string> names;
  for (const auto& seg : chain_.segments)
    if (seg.getJoint().getType() != KDL::Joint::None) names.push_back(seg.getJoint().getName());
  if (names.size() != static_cast<size_t>(kArmJoints))
    throw std::runtime_error("chain '" + base + "' -> '" + tip + "' does not have 7 joints");
  for (int j = 0; j < kArmJoints; ++j) {
    if (names[j] != model.jointNames()[arm * kArmJoints + j])
      throw std::runtime_error("chain '" + base + "' -> '" + tip + "' is not the " + armName(arm) +
                               " arm (joint " + names[j] + ")");
    lower_[j] = model.lower()[arm * kArmJoints + j];
    upper_[j] = model.upper()[arm * kArmJoints + j];
  }
  std::vector<Eigen::Isometry3d> frames;
  model.forward(Vector14::Zero(), &frames);
  world_T_base_ = frames[ib];
  fk_ = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain_);
  lma_ = std::make_unique<KDL::ChainIkSolverPos_LMA>(chain_, 1e-7, 300, 1e-15);
  jac_ = std::make_unique<KDL::ChainJntToJacSolver>(chain_);

  // Screw axes at q = 0 from the tree: a joint frame's origin lies on its axis.
  for (size_t i = 0; i < model.links().size(); ++i) {
    const Link& l = model.links()[i];
    if (l.joint < 0 || l.arm != arm) continue;
    const int j = l.joint - arm * kArmJoints;
    w_[j] = (frames[i].linear() * l.axis).normalized();
    r_[j] = frames[i].translation();
  }
  m_inv_ = frames[it].inverse();
  double res_s, res_w;
  shoulder_ = meet(&w_[0], &r_[0], &res_s);
  wrist_ = meet(&w_[4], &r_[4], &res_w);
  // A point on the J7 axis away from the wrist centre, and one off it, for subproblems 2 and 1.
  wrist_off_ = w_[6].unitOrthogonal();
  // The closed form needs intersecting axes (up to the URDF's rounding of the angles) and a J4
  // axis off the shoulder point.
  const double d4 = ((shoulder_ - r_[3]) - w_[3] * w_[3].dot(shoulder_ - r_[3])).norm();
  closed_form_ = res_s < 1e-5 && res_w < 1e-5 && d4 > 1e-3;
}

Eigen::Isometry3d ArmKinematics::forward(const Vector7& q) const {
  KDL::JntArray jq(kArmJoints);
  for (int j = 0; j < kArmJoints; ++j) jq(j) = q[j];
  KDL::Frame f;
  fk_->JntToCart(jq, f);
  return world_T_base_ * toEigen(f);
}

void ArmKinematics::error(const Vector7& q, const Eigen::Isometry3d& pose, double* pos,
                          double* rot) const {
  const Eigen::Isometry3d f = forward(q);
  *pos = (f.translation() - pose.translation()).norm();
  *rot = Eigen::AngleAxisd(f.linear().transpose() * pose.linear()).angle();
}

bool ArmKinematics::wrapToLimits(Vector7* q, const Vector7& seed) const {
  for (int j = 0; j < kArmJoints; ++j) {
    double v = std::remainder((*q)[j], 2 * M_PI);
    // Among v + 2 pi k within limits, take the one nearest the seed.
    double best = NAN, bd = 1e300;
    for (int k = -2; k <= 2; ++k) {
      const double c = v + 2 * M_PI * k;
      if (c < lower_[j] - 1e-9 || c > upper_[j] + 1e-9) continue;
      if (std::abs(c - seed[j]) < bd) {
        bd = std::abs(c - seed[j]);
        best = std::max(lower_[j], std::min(upper_[j], c));
      }
    }
    if (std::isnan(best)) return false;
    (*q)[j] = best;
  }
  return true;
}

bool ArmKinematics::closedForm(const Eigen::Isometry3d& pose, double q3,
                               std::vector<Vector7>* out) const {
  out->clear();
  const Eigen::Isometry3d gd = pose * m_inv_;  // = e1 e2 ... e7 (product of exponentials)
  const Eigen::Vector3d wt = gd * wrist_;
  const double d = (wt - shoulder_).norm();
  double t4[2];
  const int n4 = pk3(w_[3], r_[3], wrist_, shoulder_, d, t4);
  if (n4 == 0) return false;
  const Eigen::Isometry3d e3 = screw(w_[2], r_[2], q3);
  for (int i4 = 0; i4 < n4; ++i4) {
    const Eigen::Isometry3d e34 = e3 * screw(w_[3], r_[3], t4[i4]);
    double t1[2], t2[2];
    const int n12 = pk2(w_[0], w_[1], shoulder_, e34 * wrist_, wt, t1, t2);
    for (int i12 = 0; i12 < n12; ++i12) {
      const Eigen::Isometry3d e14 =
          screw(w_[0], r_[0], t1[i12]) * screw(w_[1], r_[1], t2[i12]) * e34;
      const Eigen::Isometry3d gw = e14.inverse() * gd;  // = e5 e6 e7, fixes the wrist centre
      const Eigen::Vector3d p7 = wrist_ + w_[6];
      double t5[2], t6[2];
      const int n56 = pk2(w_[4], w_[5], wrist_, p7, gw * p7, t5, t6);
      for (int i56 = 0; i56 < n56; ++i56) {
        const Eigen::Isometry3d e56 = screw(w_[4], r_[4], t5[i56]) * screw(w_[5], r_[5], t6[i56]);
        const Eigen::Vector3d po = wrist_ + wrist_off_;
        const double t7 = pk1(w_[6], wrist_, po, e56.inverse() * gw * po);
        Vector7 q;
        q << t1[i12], t2[i12], q3, t4[i4], t5[i56], t6[i56], t7;
        out->push_back(q);
      }
    }
  }
  return true;
}

bool ArmKinematics::polish(Vector7* q, const Eigen::Isometry3d& pose) const {
  // Damped Gauss-Newton on the exact chain: the closed form assumes axes that meet exactly, which
  // the URDF's rounded angles miss by ~1e-7, so one or two steps take it to machine precision.
  KDL::JntArray jq(kArmJoints);
  KDL::Jacobian jac(kArmJoints);
  const Eigen::Isometry3d target = world_T_base_.inverse() * pose;
  for (int it = 0; it < 6; ++it) {
    for (int j = 0; j < kArmJoints; ++j) jq(j) = (*q)[j];
    KDL::Frame f;
    fk_->JntToCart(jq, f);
    const Eigen::Isometry3d cur = toEigen(f);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = target.translation() - cur.translation();
    const Eigen::AngleAxisd aa(target.linear() * cur.linear().transpose());
    e.tail<3>() = aa.angle() * aa.axis();
    if (e.head<3>().norm() < 1e-12 && e.tail<3>().norm() < 1e-12) break;
    jac_->JntToJac(jq, jac);
    const Eigen::Matrix<double, 6, 7> j = jac.data;
    const Eigen::Matrix<double, 6, 6> jjt =
        j * j.transpose() + 1e-10 * Eigen::Matrix<double, 6, 6>::Identity();
    *q += j.transpose() * jjt.ldlt().solve(e);
  }
  return true;
}

bool ArmKinematics::accepted(Vector7* q, const Eigen::Isometry3d& pose, const Vector7& seed,
                             const IkOptions& opt) const {
  if (!wrapToLimits(q, seed)) return false;
  double ep, er;
  error(*q, pose, &ep, &er);
  if (ep > opt.position_tolerance || er > opt.orientation_tolerance) {
    polish(q, pose);
    if (!wrapToLimits(q, seed)) return false;
    error(*q, pose, &ep, &er);
    if (ep > opt.position_tolerance || er > opt.orientation_tolerance) return false;
  }
  return !opt.accept || opt.accept(*q);
}

bool ArmKinematics::numeric(const Eigen::Isometry3d& pose, const Vector7& seed,
                            const IkOptions& opt, double deadline, Vector7* q) {
  const KDL::Frame target = toKdl(world_T_base_.inverse() * pose);
  KDL::JntArray in(kArmJoints), sol(kArmJoints);
  // Restarts seeded from the query (and the base seed), not from the queries before it.
  std::seed_seq sequence{random_seed_, hashBytes(pose.data(), 16 * sizeof(double)),
                         hashBytes(seed.data(), kArmJoints * sizeof(double))};
  std::mt19937 rng(sequence);
  bool found = false;
  double best = 1e300;
  for (int attempt = 0; now() < deadline; ++attempt) {
    for (int j = 0; j < kArmJoints; ++j) {
      std::uniform_real_distribution<double> u(lower_[j], upper_[j]);
      in(j) = attempt == 0 ? seed[j] : u(rng);
    }
    if (lma_->CartToJnt(in, target, sol) < 0) continue;
    Vector7 c;
    for (int j = 0; j < kArmJoints; ++j) c[j] = sol(j);
    if (!accepted(&c, pose, seed, opt)) continue;
    const double dist = (c - seed).norm();
    if (dist < best) {
      best = dist;
      *q = c;
      found = true;
    }
    break;  // the first valid restart: restarts are random, so later ones are not nearer on average
  }
  return found;
}

IkResult ArmKinematics::solve(const Eigen::Isometry3d& pose, const Vector7& seed_in,
                              const IkOptions& opt) {
  const double t0 = now();
  const double deadline = t0 + opt.timeout;
  IkResult res;
  Vector7 seed = seed_in;
  for (int j = 0; j < kArmJoints; ++j)
    if (!std::isfinite(seed[j])) seed[j] = 0.5 * (lower_[j] + upper_[j]);
  bool reachable = true;
  if (closed_form_) {
    std::vector<Vector7> sols;
    const int n = std::max(8, opt.q3_samples);
    const double step = (upper_[2] - lower_[2]) / n;
    const double s3 = std::max(lower_[2], std::min(upper_[2], seed[2]));
    // J3 values ordered by distance from the seed's, so the first J3 with a solution is the
    // nearest one along the redundancy.
    for (int k = 0; k <= 2 * n && reachable; ++k) {
      const double q3 = s3 + (k % 2 == 1 ? 1 : -1) * ((k + 1) / 2) * step;
      if (q3 < lower_[2] - 1e-12 || q3 > upper_[2] + 1e-12) continue;
      if (!closedForm(pose, q3, &sols)) {
        reachable = false;  // the wrist centre's distance from the shoulder is out of range
        break;
      }
      // Nearest first; each is polished to machine precision before the (costly) accept test.
      std::vector<std::pair<double, Vector7>> cands;
      for (Vector7 q : sols)
        if (wrapToLimits(&q, seed)) cands.emplace_back((q - seed).norm(), q);
      std::sort(cands.begin(), cands.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      for (auto& [dist, q] : cands) {
        polish(&q, pose);
        if (!accepted(&q, pose, seed, opt)) continue;
        res.q = q;
        res.success = true;
        res.analytic = true;
        break;
      }
      if (res.success) break;
      if (k % 16 == 15 && now() > deadline) break;
    }
  }
  if (!res.success && reachable && opt.numeric_fallback && now() < deadline)
    res.success = numeric(pose, seed, opt, deadline, &res.q);
  res.solve_time = now() - t0;
  if (!res.success)
    res.error = !reachable ? "pose out of reach of the " + std::string(armName(arm_)) + " arm"
                           : "no IK solution within joint limits" +
                                 std::string(opt.accept ? " and free of collision" : "") +
                                 " found in " + std::to_string(opt.timeout) + " s";
  return res;
}

}  // namespace dual_arm_htn

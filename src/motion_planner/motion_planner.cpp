#include "dual_arm_htn/motion_planner.h"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/kpiece/KPIECE1.h>
#include <ompl/geometric/planners/kpiece/LBKPIECE1.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace dual_arm_htn {

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int activeOf(const std::string& arm) {
  if (arm == "picker") return kActivePicker;
  if (arm == "catcher") return kActiveCatcher;
  if (arm == "both") return kActiveBoth;
  return 0;
}

// First joint index and count of the planned joints.
int offsetOf(int active) { return active == kActiveCatcher ? kArmJoints : 0; }
int dimOf(int active) { return active == kActiveBoth ? kAllJoints : kArmJoints; }

void put(std::string* key, const void* p, size_t n) { key->append(static_cast<const char*>(p), n); }
void put(std::string* key, const std::vector<double>& v) {
  const size_t n = v.size();
  put(key, &n, sizeof n);
  put(key, v.data(), n * sizeof(double));
}
void put(std::string* key, const Eigen::Isometry3d& t) { put(key, t.data(), 16 * sizeof(double)); }

bool finitePose(const Eigen::Isometry3d& t) { return t.matrix().allFinite(); }

}  // namespace

namespace {

// A uniform sampler whose random source is seeded by the query that allocates it.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed) : RealVectorStateSampler(space) {
    reseed(seed);
  }
  void reseed(std::uint32_t seed) { rng_.setLocalSeed(seed); }
};

// An OMPL planner or path simplifier whose own random source can be reseeded for each query.
template <class P>
class Seeded : public P {
 public:
  using P::P;
  void reseed(std::uint32_t seed) { this->rng_.setLocalSeed(seed); }
};

// OMPL refuses a zero seed.
std::uint32_t nonZero(std::uint32_t s) { return s == 0 ? 1 : s; }

}  // namespace

struct MotionPlanner::Space {
  int active = 0, dim = 0, offset = 0;
  ob::StateSpacePtr space;
  ob::SpaceInformationPtr si;
  ob::PlannerPtr planner;
  std::function<void(std::uint32_t)> reseed_planner;  // its own random source
  std::shared_ptr<Seeded<og::PathSimplifier>> simplifier;
  // The query's seed, for the samplers the planner allocates during the query (and the last one
  // allocated, reseeded by the next query if the planner keeps it).
  std::uint32_t query_seed = 1;
  std::weak_ptr<SeededSampler> sampler;

  // Every random source of this space restarts from the query's seed: the answer to a query
  // depends on the query alone, not on the queries before it.
  void reseed(std::uint32_t seed) {
    query_seed = nonZero(seed);
    if (reseed_planner) reseed_planner(nonZero(seed * 2654435761u + 1));
    simplifier->reseed(nonZero(seed * 2246822519u + 2));
    if (auto s = sampler.lock()) s->reseed(query_seed);
  }
};

namespace {

// OMPL's segment check, replaced by the certified one of MotionPlanner::segmentFree.
class CertifiedMotionValidator : public ob::MotionValidator {
 public:
  CertifiedMotionValidator(ob::SpaceInformation* si, std::function<Vector14(const ob::State*)> full,
                           std::function<bool(const Vector14&, const Vector14&, double*)> free)
      : ob::MotionValidator(si), full_(std::move(full)), free_(std::move(free)) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = free_(full_(s1), full_(s2), nullptr);
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    double lv = 0.0;
    const bool ok = free_(full_(s1), full_(s2), &lv);
    if (!ok) {
      last_valid.second = lv;
      if (last_valid.first) si_->getStateSpace()->interpolate(s1, s2, lv, last_valid.first);
      ++invalid_;
    } else {
      ++valid_;
    }
    return ok;
  }

 private:
  std::function<Vector14(const ob::State*)> full_;
  std::function<bool(const Vector14&, const Vector14&, double*)> free_;
};

// An OMPL planner whose RRT step (range) is set when given (> 0); OMPL's default otherwise. With
// `reseed`, its own random source is reseeded by each query (BiTRRT has none of its own).
template <class P>
ob::PlannerPtr withRange(const ob::SpaceInformationPtr& si, double range,
                         std::function<void(std::uint32_t)>* reseed) {
  auto p = std::make_shared<P>(si);
  if (range > 0) p->setRange(range);
  if constexpr (std::is_base_of_v<og::BiTRRT, P>) {
    *reseed = nullptr;
  } else {
    *reseed = [p](std::uint32_t s) { p->reseed(s); };
  }
  return p;
}

ob::PlannerPtr makePlanner(const std::string& name, const ob::SpaceInformationPtr& si, double range,
                           std::function<void(std::uint32_t)>* reseed) {
  ob::PlannerPtr p;
  if (name == "RRTConnect") {
    p = withRange<Seeded<og::RRTConnect>>(si, range, reseed);
  } else if (name == "RRT") {
    p = withRange<Seeded<og::RRT>>(si, range, reseed);
  } else if (name == "BiTRRT") {
    p = withRange<og::BiTRRT>(si, range, reseed);
  } else if (name == "LBKPIECE1") {
    p = withRange<Seeded<og::LBKPIECE1>>(si, range, reseed);
  } else if (name == "KPIECE1") {
    p = withRange<Seeded<og::KPIECE1>>(si, range, reseed);
  } else if (name == "PRM") {
    auto prm = std::make_shared<Seeded<og::PRM>>(si);
    *reseed = [prm](std::uint32_t s) { prm->reseed(s); };
    p = prm;
  } else {
    throw std::invalid_argument("unknown planner '" + name +
                                "' (RRTConnect, RRT, BiTRRT, LBKPIECE1, KPIECE1, PRM)");
  }
  p->setup();
  return p;
}

}  // namespace

MotionPlanner::MotionPlanner(const std::string& urdf, const PlannerConfig& config)
    : config_(config) {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  // Every random source a query uses is reseeded by the query from config_.seed (Space::reseed,
  // ArmKinematics::setRandomSeed). OMPL's global seed (once a process: it cannot change after the
  // first random number) makes the sources OMPL creates on its own start from it, not the clock.
  static std::once_flag global_seed;
  std::call_once(global_seed, [this] { ompl::RNG::setSeed(nonZero(config_.seed)); });
  if (!(config_.default_time_limit > 0))
    throw std::invalid_argument("default_time_limit must be > 0");
  if (!(config_.resample_step > 0)) throw std::invalid_argument("resample_step must be > 0");
  if (!(config_.blend_deviation >= 0)) throw std::invalid_argument("blend_deviation must be >= 0");
  if (!(config_.cartesian_step > 0) || !(config_.cartesian_rot_step > 0) ||
      !(config_.cartesian_max_joint_step > 0))
    throw std::invalid_argument("cartesian steps must be > 0");
  if (!(config_.ik_timeout > 0)) throw std::invalid_argument("ik_timeout must be > 0");
  if (!(config_.clearance > 0)) throw std::invalid_argument("clearance must be > 0");
  for (int j = 0; j < kAllJoints; ++j)
    if (!(config_.max_velocity[j] > 0) || !(config_.max_acceleration[j] > 0))
      throw std::invalid_argument("joint velocity and acceleration limits must be > 0");
  model_ = std::make_unique<RobotModel>(urdf);
  scene_ = std::make_unique<CollisionScene>(*model_, std::vector<double>{0.0, config_.clearance},
                                            config_.allowed_pairs);
  for (int a = 0; a < 2; ++a) {
    kin_[a] =
        std::make_unique<ArmKinematics>(*model_, a, config_.base_link[a], config_.tip_link[a]);
    kin_[a]->setRandomSeed(config_.seed * 2u + static_cast<unsigned>(a));
    for (int j = 0; j < kArmJoints; ++j) {
      const double h = config_.home[a][j];
      if (!(h >= model_->lower()[a * kArmJoints + j] && h <= model_->upper()[a * kArmJoints + j]))
        throw std::invalid_argument(std::string(armName(a)) + " home is outside the joint limits");
    }
  }
  base_q_ << config_.home[0], config_.home[1];
  for (int active = 1; active <= 3; ++active) {
    auto sp = std::make_unique<Space>();
    sp->active = active;
    sp->dim = dimOf(active);
    sp->offset = offsetOf(active);
    auto rv = std::make_shared<ob::RealVectorStateSpace>(sp->dim);
    ob::RealVectorBounds bounds(sp->dim);
    for (int j = 0; j < sp->dim; ++j) {
      bounds.setLow(j, model_->lower()[sp->offset + j]);
      bounds.setHigh(j, model_->upper()[sp->offset + j]);
    }
    rv->setBounds(bounds);
    Space* raw = sp.get();
    rv->setStateSamplerAllocator([raw](const ob::StateSpace* space) {
      auto sampler = std::make_shared<SeededSampler>(space, raw->query_seed);
      raw->sampler = sampler;
      return sampler;
    });
    sp->space = rv;
    sp->si = std::make_shared<ob::SpaceInformation>(sp->space);
    const int off = sp->offset, dim = sp->dim;
    auto full = [this, off, dim](const ob::State* s) {
      Vector14 q = base_q_;
      const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
      for (int j = 0; j < dim; ++j) q[off + j] = v[j];
      return q;
    };
    sp->si->setStateValidityChecker(
        [this, full, active](const ob::State* s) { return stateValid(full(s), active, false); });
    sp->si->setMotionValidator(std::make_shared<CertifiedMotionValidator>(
        sp->si.get(), full, [this, active](const Vector14& a, const Vector14& b, double* lv) {
          return segmentFree(a, b, active, false, lv);
        }));
    sp->si->setup();
    sp->planner = makePlanner(config_.planner, sp->si, config_.range, &sp->reseed_planner);
    sp->simplifier = std::make_shared<Seeded<og::PathSimplifier>>(sp->si);
    spaces_[active - 1] = std::move(sp);
  }
}

MotionPlanner::~MotionPlanner() = default;

bool MotionPlanner::stateValid(const Vector14& q, int active, bool ignore_pieces) {
  return !scene_->inCollision(q, 1, active, ignore_pieces);
}

bool MotionPlanner::segmentFree(const Vector14& a, const Vector14& b, int active,
                                bool ignore_pieces, double* last_valid) {
  if (last_valid) *last_valid = 0.0;
  const Vector14 d = b - a;
  const double keep = scene_->padding(1);
  double s = 0.0;
  for (;;) {
    const Vector14 q = a + s * d;
    // The share of the remaining step that no contact can interrupt (conservative advancement).
    const double step = scene_->safeStep(q, (1.0 - s) * d, active, ignore_pieces, keep);
    if (step < 0.0) return false;  // touching, or closer than the planning clearance
    if (last_valid) *last_valid = s;
    if (s >= 1.0) return true;
    // Every pair is >= keep apart, so each step moves some point by >= keep: the walk ends.
    s = step >= 1.0 ? 1.0 : s + (1.0 - s) * step;
  }
}

bool MotionPlanner::parseJoints(const std::vector<double>& v, int arm, const char* what, Vector7* q,
                                std::string* error) const {
  if (v.empty()) {
    *q = config_.home[arm];
    return true;
  }
  if (v.size() != static_cast<size_t>(kArmJoints)) {
    *error = std::string(what) + ": expected 7 joint values for the " + armName(arm) + ", got " +
             std::to_string(v.size());
    return false;
  }
  for (int j = 0; j < kArmJoints; ++j) {
    const double x = v[j], lo = model_->lower()[arm * kArmJoints + j],
                 hi = model_->upper()[arm * kArmJoints + j];
    if (!std::isfinite(x)) {
      *error = std::string(what) + ": joint " + std::to_string(j + 1) + " is not a finite number";
      return false;
    }
    // A hair outside the limits (rounding by a driver) is clamped, more is an error.
    if (x < lo - 1e-6 || x > hi + 1e-6) {
      std::ostringstream os;
      os << what << ": " << model_->jointNames()[arm * kArmJoints + j] << " = " << x
         << " is outside its limits [" << lo << ", " << hi << "]";
      *error = os.str();
      return false;
    }
    (*q)[j] = std::max(lo, std::min(hi, x));
  }
  return true;
}

bool MotionPlanner::fullState(const std::string& arm, const std::vector<double>& start,
                              const std::vector<double>& other, int* active, Vector14* q,
                              std::string* error) const {
  *active = activeOf(arm);
  if (*active == 0) {
    *error = "unknown arm '" + arm + "' (picker, catcher or both)";
    return false;
  }
  Vector7 p, c;
  if (*active == kActiveBoth) {
    if (start.size() != static_cast<size_t>(kAllJoints)) {
      *error = "start: expected 14 joint values (picker first) for both arms, got " +
               std::to_string(start.size());
      return false;
    }
    if (!other.empty()) {
      *error = "other_joints must be empty when both arms move";
      return false;
    }
    if (!parseJoints({start.begin(), start.begin() + 7}, kPicker, "start", &p, error) ||
        !parseJoints({start.begin() + 7, start.end()}, kCatcher, "start", &c, error))
      return false;
  } else {
    const int a = *active == kActivePicker ? kPicker : kCatcher;
    if (start.empty()) {
      *error = "start: expected 7 joint values for the " + std::string(armName(a)) + ", got 0";
      return false;
    }
    Vector7& mine = a == kPicker ? p : c;
    Vector7& theirs = a == kPicker ? c : p;
    if (!parseJoints(start, a, "start", &mine, error) ||
        !parseJoints(other, 1 - a, "other_joints", &theirs, error))
      return false;
  }
  *q << p, c;
  return true;
}

std::string MotionPlanner::collisionText(const Vector14& q, int active, bool ignore_pieces) {
  std::vector<std::string> contacts;
  scene_->inCollision(q, 1, active, ignore_pieces, &contacts);
  std::string s;
  for (const auto& c : contacts) {
    std::string pair = c;
    pair.replace(pair.find(' '), 1, " - ");
    s += (s.empty() ? "" : ", ") + pair;
  }
  if (!scene_->inCollision(q, 0, active, ignore_pieces))
    s += " (closer than the clearance of " + std::to_string(scene_->padding(1)) + " m)";
  return s;
}

IkResult MotionPlanner::computeIk(const std::string& arm, const Eigen::Isometry3d& pose,
                                  const std::vector<double>& seed, double timeout,
                                  bool avoid_collisions, const std::vector<double>& other) {
  IkResult res;
  const int a = armIndex(arm);
  if (a < 0) {
    res.error = "unknown arm '" + arm + "' (picker or catcher)";
    return res;
  }
  if (!finitePose(pose)) {
    res.error = "pose is not finite";
    return res;
  }
  if (!std::isfinite(timeout) || timeout < 0) {
    res.error = "timeout must be >= 0 (0 = default)";
    return res;
  }
  Vector7 s, o;
  if (seed.empty()) {
    s = 0.5 * (kin_[a]->lower() + kin_[a]->upper());
  } else if (!parseJoints(seed, a, "seed", &s, &res.error)) {
    return res;
  }
  if (!parseJoints(other, 1 - a, "other_joints", &o, &res.error)) return res;
  IkOptions opt;
  opt.timeout = timeout > 0 ? timeout : config_.ik_timeout;
  const int active = a == kPicker ? kActivePicker : kActiveCatcher;
  if (avoid_collisions)
    opt.accept = [this, a, o, active](const Vector7& q) {
      Vector14 full;
      if (a == kPicker)
        full << q, o;
      else
        full << o, q;
      return stateValid(full, active, false);
    };
  return kin_[a]->solve(pose, s, opt);
}

StateCheckResult MotionPlanner::checkState(const std::vector<double>& picker,
                                           const std::vector<double>& catcher) {
  StateCheckResult res;
  Vector7 p, c;
  if (!parseJoints(picker, kPicker, "picker_joints", &p, &res.error) ||
      !parseJoints(catcher, kCatcher, "catcher_joints", &c, &res.error))
    return res;
  Vector14 q;
  q << p, c;
  res.success = true;
  res.in_collision = scene_->inCollision(q, 0, kActiveBoth, false, &res.contacts);
  return res;
}

int MotionPlanner::updateScene(const std::vector<PieceObject>& pieces, const HeldPiece* held) {
  scene_->setPieces(pieces);
  scene_->setHeld(held);
  cache_.clear();
  return ++scene_version_;
}

TrajectoryResult MotionPlanner::finish(const std::vector<Vector14>& path, int active, double t0,
                                       bool ignore_pieces, double deviation) {
  TrajectoryResult res;
  const int off = offsetOf(active), dim = dimOf(active);
  for (int j = 0; j < dim; ++j) res.joint_names.push_back(model_->jointNames()[off + j]);
  for (const Vector14& q : path) res.path.push_back(q.segment(off, dim));
  // The corners rounded as far as `deviation` allows and their arcs keep the clearance: an arc
  // that does not is rounded less (a quarter) until it lies within kArcTolerance of the checked
  // polyline, where it is taken as checked.
  const std::vector<Eigen::VectorXd> w = dropRepeats(res.path);
  std::vector<double> dev(w.size() >= 2 ? w.size() - 2 : 0, deviation);
  Vector14 a = path.front(), b = path.front();
  for (;;) {
    BlendedPath blended(w, dev);
    bool rounded = true;
    for (size_t c = 0; c < dev.size(); ++c) {
      if (!blended.blended(c) || dev[c] <= kArcTolerance) continue;
      const std::vector<Eigen::VectorXd> arc = blended.arcPoints(c, kArcTolerance);
      for (size_t k = 0; k + 1 < arc.size(); ++k) {
        a.segment(off, dim) = arc[k];
        b.segment(off, dim) = arc[k + 1];
        if (segmentFree(a, b, active, ignore_pieces)) continue;
        dev[c] = std::max(0.25 * dev[c], kArcTolerance);
        rounded = false;
        break;
      }
    }
    if (!rounded) continue;
    res.trajectory =
        parameterize(blended, config_.max_velocity.segment(off, dim),
                     config_.max_acceleration.segment(off, dim), config_.resample_step);
    break;
  }
  res.duration = res.trajectory.duration;
  res.success = true;
  res.fraction = 1.0;
  res.planning_time = now() - t0;
  return res;
}

std::vector<Eigen::VectorXd> MotionPlanner::homeFirst(const Vector14& start, const Vector14& goal,
                                                      const Vector14& home, int active) const {
  const int off = offsetOf(active), dim = dimOf(active);
  // The leads (trajectory.h staggered()) to try, in order: the joints that move towards home
  // first (out of the way, then in: a straight line that collides often passes too low or too
  // close to the other arm), all at once, all as late as they can, and for both arms each arm
  // first.
  std::vector<Eigen::VectorXd> leads;
  Eigen::VectorXd lead(dim);
  for (int j = 0; j < dim; ++j)
    lead[j] = std::abs(goal[off + j] - home[off + j]) < std::abs(start[off + j] - home[off + j])
                  ? 0.0
                  : 1.0;
  leads.push_back(lead);
  leads.push_back(Eigen::VectorXd::Zero(dim));
  leads.push_back(Eigen::VectorXd::Ones(dim));
  if (active == kActiveBoth) {
    lead.setZero();
    lead.tail(kArmJoints).setOnes();
    leads.push_back(lead);
    leads.push_back(Eigen::VectorXd::Ones(dim) - lead);
  }
  std::vector<Eigen::VectorXd> out;
  for (const Eigen::VectorXd& l : leads)
    if (std::find(out.begin(), out.end(), l) == out.end()) out.push_back(l);
  return out;
}

bool MotionPlanner::curveFree(const TimedPath& t, int active, TrajectoryResult* out, double t0) {
  const int off = offsetOf(active), dim = dimOf(active);
  const std::vector<Eigen::VectorXd> pts = chordPoints(t, kArcTolerance);
  Vector14 a = base_q_, b = base_q_;
  // A cheap look first: a few of its states (most curves that collide do so at one of them).
  for (int k = 1; k < 16; ++k) {
    a.segment(off, dim) = pts[k * (pts.size() - 1) / 16];
    if (!stateValid(a, active, false)) return false;
  }
  for (size_t k = 0; k + 1 < pts.size(); ++k) {
    a.segment(off, dim) = pts[k];
    b.segment(off, dim) = pts[k + 1];
    if (!segmentFree(a, b, active, false)) return false;
  }
  *out = TrajectoryResult();
  for (int j = 0; j < dim; ++j) out->joint_names.push_back(model_->jointNames()[off + j]);
  out->path = pts;
  out->trajectory = t;
  out->duration = t.duration;
  out->success = true;
  out->fraction = 1.0;
  out->planning_time = now() - t0;
  return true;
}

bool MotionPlanner::staggeredMove(const Vector14& start, const Vector14& goal, const Vector14& home,
                                  int active, double t0, TrajectoryResult* out) {
  const int off = offsetOf(active), dim = dimOf(active);
  for (const Eigen::VectorXd& lead : homeFirst(start, goal, home, active)) {
    const TimedPath t =
        staggered(start.segment(off, dim), goal.segment(off, dim), lead,
                  config_.max_velocity.segment(off, dim),
                  config_.max_acceleration.segment(off, dim), config_.resample_step);
    if (curveFree(t, active, out, t0)) return true;
  }
  return false;
}

double MotionPlanner::restToRestBound(const Vector14& start, const Vector14& goal,
                                      int active) const {
  double t = 0.0;
  for (int j = offsetOf(active); j < offsetOf(active) + dimOf(active); ++j)
    t = std::max(t, restToRestTime(goal[j] - start[j], config_.max_velocity[j],
                                   config_.max_acceleration[j]));
  return t;
}

bool MotionPlanner::staggeredWay(const Vector14& start, const Vector14& goal, const Vector14& home,
                                 int active, double t0, TrajectoryResult* out) {
  const int off = offsetOf(active), dim = dimOf(active);
  const Eigen::VectorXd vmax = config_.max_velocity.segment(off, dim),
                        amax = config_.max_acceleration.segment(off, dim);
  // Which joints leave the line towards home: all of them; for both arms, one arm alone (the
  // other goes its own way); and of each arm, its shoulder and elbow (J1-J4) or only the two that
  // lift the forearm (J2, J4): the obstacle in the way is mostly the other arm or the sphere it
  // holds, which a higher or drawn-in arm passes.
  std::vector<Vector14> masks{Vector14::Ones()};
  for (int a = 0; a < 2; ++a) {
    if (!(active & (1 << a))) continue;
    Vector14 m = Vector14::Zero();
    if (active == kActiveBoth) {
      m.segment(a * kArmJoints, kArmJoints).setOnes();
      masks.push_back(m);
      m.setZero();
    }
    m.segment(a * kArmJoints, 4).setOnes();
    masks.push_back(m);
    m.setZero();
    m[a * kArmJoints + 1] = m[a * kArmJoints + 3] = 1.0;
    masks.push_back(m);
  }
  struct Way {
    double duration;
    size_t lead;
    Vector14 via;
  };
  const std::vector<Eigen::VectorXd> leads = homeFirst(start, goal, home, active);
  std::vector<Way> ways;
  for (size_t l = 0; l < leads.size(); ++l)
    for (const Vector14& m : masks)
      for (double from : kStaggeredViaFrom)
        for (double f : config_.staggered_via_fractions) {
          const Vector14 mid = start + from * (goal - start);
          const Vector14 via = mid + f * m.cwiseProduct(home - mid);
          if ((via - mid).norm() < 1e-9) continue;  // the mask's joints are home already
          ways.push_back({staggeredViaTime(start.segment(off, dim), via.segment(off, dim),
                                           goal.segment(off, dim), vmax, amax),
                          l, via});
        }
  // The fastest first; of equal ones, the earlier made (deterministic).
  std::stable_sort(ways.begin(), ways.end(),
                   [](const Way& x, const Way& y) { return x.duration < y.duration; });
  const size_t tries = std::min(ways.size(), kMaxStaggeredWays);
  for (size_t k = 0; k < tries; ++k) {
    const Way& w = ways[k];
    const TimedPath t =
        staggeredVia(start.segment(off, dim), w.via.segment(off, dim), goal.segment(off, dim),
                     leads[w.lead], vmax, amax, config_.resample_step);
    if (curveFree(t, active, out, t0)) return true;
  }
  return false;
}

bool MotionPlanner::cacheLookup(const std::string& key, double t0, TrajectoryResult* out) const {
  auto hit = cache_.find(key);
  if (hit == cache_.end()) return false;
  *out = hit->second;
  out->cached = true;
  out->planning_time = now() - t0;
  return true;
}

TrajectoryResult MotionPlanner::cacheStore(const std::string& key, const TrajectoryResult& r) {
  if (cache_.size() >= config_.cache_size) cache_.clear();
  cache_[key] = r;
  return r;
}

TrajectoryResult MotionPlanner::plan(const PlanRequest& req) {
  const double t0 = now();
  TrajectoryResult fail;
  auto error = [&](const std::string& e) {
    fail.error = e;
    fail.planning_time = now() - t0;
    return fail;
  };
  int active;
  Vector14 start;
  if (!fullState(req.arm, req.start, req.other, &active, &start, &fail.error))
    return error(fail.error);
  const int off = offsetOf(active), dim = dimOf(active);
  if (!std::isfinite(req.time_limit) || req.time_limit < 0)
    return error("time_limit must be >= 0 (0 = the default)");
  const double limit = req.time_limit > 0 ? req.time_limit : config_.default_time_limit;
  if (!req.goal.empty() && !req.goal_poses.empty())
    return error("give goal or goal_poses, not both");
  if (req.goal.empty() && req.goal_poses.empty()) return error("no goal: give goal or goal_poses");
  for (const auto& p : req.goal_poses)
    if (!finitePose(p)) return error("goal_poses: a pose is not finite");

  std::string key = "plan";
  key += req.arm;
  put(&key, req.start);
  put(&key, req.goal);
  for (const auto& p : req.goal_poses) put(&key, p);
  put(&key, req.other);
  // The query's own seed: from the query and the base seed alone (not the scene's version, which
  // counts updates), so the same query in the same scene gets the same path.
  const std::uint32_t query_seed =
      hashBytes(key.data(), key.size(), hashBytes(&config_.seed, sizeof config_.seed));
  put(&key, &scene_version_, sizeof scene_version_);
  TrajectoryResult hit;
  if (cacheLookup(key, t0, &hit)) return hit;
  auto remember = [&](const TrajectoryResult& r) { return cacheStore(key, r); };

  base_q_ = start;
  if (!stateValid(start, active, false))
    return error("start in collision: " + collisionText(start, active, false));
  Vector14 goal = start;
  if (!req.goal.empty()) {
    if (req.goal.size() != static_cast<size_t>(dim))
      return error("goal: expected " + std::to_string(dim) + " joint values, got " +
                   std::to_string(req.goal.size()));
    Vector7 g;
    for (int a = 0; a < 2; ++a) {
      if (!(active & (1 << a))) continue;
      const int o = active == kActiveBoth ? a * kArmJoints : 0;
      if (!parseJoints({req.goal.begin() + o, req.goal.begin() + o + kArmJoints}, a, "goal", &g,
                       &fail.error))
        return error(fail.error);
      goal.segment(a * kArmJoints, kArmJoints) = g;
    }
  } else {
    const size_t want = active == kActiveBoth ? 2 : 1;
    if (req.goal_poses.size() != want)
      return error("goal_poses: expected " + std::to_string(want) + " pose(s), got " +
                   std::to_string(req.goal_poses.size()));
    // IK nearest the start, free of collision with the other arm where it is at that moment;
    // for both arms the catcher is solved again against the picker's goal if the pair collides.
    int k = 0;
    for (int a = 0; a < 2; ++a) {
      if (!(active & (1 << a))) continue;
      IkOptions opt;
      opt.timeout = config_.ik_timeout;
      const int one = a == kPicker ? kActivePicker : kActiveCatcher;
      opt.accept = [this, a, one](const Vector7& q) {
        Vector14 full = base_q_;
        full.segment(a * kArmJoints, kArmJoints) = q;
        return stateValid(full, one, false);
      };
      IkResult ik =
          kin_[a]->solve(req.goal_poses[k++], start.segment(a * kArmJoints, kArmJoints), opt);
      if (!ik.success)
        return remember(error("goal pose of the " + std::string(armName(a)) + ": " + ik.error));
      goal.segment(a * kArmJoints, kArmJoints) = ik.q;
    }
    if (active == kActiveBoth && !stateValid(goal, active, false)) {
      IkOptions opt;
      opt.timeout = config_.ik_timeout;
      opt.accept = [this, &goal](const Vector7& q) {
        Vector14 full = goal;
        full.segment(kArmJoints, kArmJoints) = q;
        return stateValid(full, kActiveBoth, false);
      };
      IkResult ik =
          kin_[kCatcher]->solve(req.goal_poses[1], start.segment(kArmJoints, kArmJoints), opt);
      if (ik.success) goal.segment(kArmJoints, kArmJoints) = ik.q;
    }
  }
  if (!stateValid(goal, active, false))
    return remember(error("goal in collision: " + collisionText(goal, active, false)));

  // Most queries of the task planner are easy: try the straight joint line first.
  if (segmentFree(start, goal, active, false))
    return remember(finish({start, goal}, active, t0, false, 0.0));

  Vector14 home = base_q_;
  for (int a = 0; a < 2; ++a)
    if (active & (1 << a)) home.segment(a * kArmJoints, kArmJoints) = config_.home[a];
  // Every joint its own fastest move, some sooner, some later: a free one takes the least time
  // any path can (the slowest joint's rest-to-rest time), so nothing else is tried.
  TrajectoryResult best;
  if (config_.staggered && staggeredMove(start, goal, home, active, t0, &best))
    return remember(best);
  // Out of the way and back with each joint its own fastest moves (a joint that turns back at
  // the way point stops there anyway, the others need not slow down for it): the fastest free one
  // of many ways, ordered by their duration before any is made.
  if (config_.staggered && staggeredWay(start, goal, home, active, t0, &best) &&
      best.duration <= (1.0 + kNearBound) * restToRestBound(start, goal, active)) {
    // Within a hair of the least time any path can take: no straight lines through a via nor
    // sampled path can be worth their planning time.
    return remember(best);
  }
  // Out of the way and back: two straight lines through a point on the way from the start (or
  // the goal) towards home, the corner rounded, often faster than a sampled path around.
  for (const Vector14* base : {&start, &goal}) {
    for (double f : config_.via_fractions) {
      const Vector14 via = *base + f * (home - *base);
      if (!stateValid(via, active, false) || !segmentFree(start, via, active, false) ||
          !segmentFree(via, goal, active, false))
        continue;
      TrajectoryResult r = finish({start, via, goal}, active, t0, false, config_.blend_deviation);
      if (!best.success || r.duration < best.duration) best = r;
    }
  }

  Space& sp = *spaces_[active - 1];
  auto pdef = std::make_shared<ob::ProblemDefinition>(sp.si);
  ob::ScopedState<> s(sp.space), g(sp.space);
  for (int j = 0; j < dim; ++j) {
    s[j] = start[off + j];
    g[j] = goal[off + j];
  }
  pdef->setStartAndGoalStates(s, g);
  sp.planner->clear();
  sp.reseed(query_seed);
  sp.planner->setProblemDefinition(pdef);
  const double left = limit - (now() - t0);
  if (left <= 0)
    return error("time limit of " + std::to_string(limit) + " s spent before planning");
  const ob::PlannerStatus st = sp.planner->solve(ob::timedPlannerTerminationCondition(left));
  if (st != ob::PlannerStatus::EXACT_SOLUTION) {
    if (best.success) return remember(best);
    // Not cached: a later try with more time may succeed.
    return error("no collision-free path found by " + config_.planner + " in " +
                 std::to_string(limit) + " s (" + st.asString() + ")");
  }
  auto path = std::static_pointer_cast<og::PathGeometric>(pdef->getSolutionPath());
  og::PathGeometric simple(*path);
  sp.simplifier->reduceVertices(simple);
  sp.simplifier->shortcutPath(simple);
  sp.simplifier->reduceVertices(simple);
  std::vector<Vector14> wp;
  for (size_t i = 0; i < simple.getStateCount(); ++i) {
    Vector14 q = base_q_;
    const double* v = simple.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
    for (int j = 0; j < dim; ++j) q[off + j] = v[j];
    wp.push_back(q);
  }
  wp.front() = start;  // exact ends, as requested
  wp.back() = goal;
  TrajectoryResult sampled = finish(wp, active, t0, false, config_.blend_deviation);
  if (best.success && best.duration <= sampled.duration) {
    best.planning_time = now() - t0;
    return remember(best);
  }
  return remember(sampled);
}

TrajectoryResult MotionPlanner::planCartesian(const CartesianRequest& req) {
  const double t0 = now();
  TrajectoryResult fail;
  auto error = [&](const std::string& e) {
    fail.error = e;
    fail.planning_time = now() - t0;
    return fail;
  };
  const int a = armIndex(req.arm);
  if (a < 0) return error("unknown arm '" + req.arm + "' (picker or catcher)");
  int active;
  Vector14 start;
  if (!fullState(req.arm, req.start, req.other, &active, &start, &fail.error))
    return error(fail.error);
  if (req.waypoints.empty()) return error("no waypoints");
  for (const auto& p : req.waypoints)
    if (!finitePose(p)) return error("waypoints: a pose is not finite");
  if (!std::isfinite(req.max_step) || req.max_step < 0)
    return error("max_step must be >= 0 (0 = default)");
  const double step = req.max_step > 0 ? req.max_step : config_.cartesian_step;
  const bool ignore = !req.check_collisions;

  std::string key = "cart";
  key += req.arm;
  put(&key, req.start);
  for (const auto& p : req.waypoints) put(&key, p);
  put(&key, req.other);
  put(&key, &step, sizeof step);
  put(&key, &ignore, sizeof ignore);
  put(&key, &scene_version_, sizeof scene_version_);
  TrajectoryResult hit;
  if (cacheLookup(key, t0, &hit)) return hit;
  auto remember = [&](const TrajectoryResult& r) { return cacheStore(key, r); };
  base_q_ = start;
  if (!stateValid(start, active, ignore))
    return error("start in collision: " + collisionText(start, active, ignore));

  ArmKinematics& kin = *kin_[a];
  Eigen::Isometry3d from = kin.forward(start.segment(a * kArmJoints, kArmJoints));
  // Counting the interpolation points first, so that `fraction` is a share of the whole move.
  std::vector<int> counts;
  int total = 0;
  {
    Eigen::Isometry3d f = from;
    for (const auto& to : req.waypoints) {
      const double dist = (to.translation() - f.translation()).norm();
      const double ang = Eigen::AngleAxisd(f.linear().transpose() * to.linear()).angle();
      const int n = std::max(
          1, static_cast<int>(std::ceil(std::max(dist / step, ang / config_.cartesian_rot_step))));
      counts.push_back(n);
      total += n;
      f = to;
    }
  }
  std::vector<Vector14> path{start};
  Vector14 q = start;
  int done = 0;
  IkOptions opt;
  opt.timeout = config_.ik_timeout;
  for (size_t w = 0; w < req.waypoints.size(); ++w) {
    const Eigen::Isometry3d& to = req.waypoints[w];
    const Eigen::Quaterniond qa(from.linear()), qb(to.linear());
    for (int k = 1; k <= counts[w]; ++k) {
      const double s = static_cast<double>(k) / counts[w];
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = (1 - s) * from.translation() + s * to.translation();
      pose.linear() = qa.slerp(s, qb).toRotationMatrix();
      const Vector7 prev = q.segment(a * kArmJoints, kArmJoints);
      IkResult ik = kin.solve(pose, prev, opt);
      std::string why;
      if (!ik.success) {
        why = "no IK solution";
      } else if ((ik.q - prev).cwiseAbs().maxCoeff() > config_.cartesian_max_joint_step) {
        why = "a joint jump of " + std::to_string((ik.q - prev).cwiseAbs().maxCoeff()) + " rad";
      } else {
        Vector14 next = q;
        next.segment(a * kArmJoints, kArmJoints) = ik.q;
        if (!segmentFree(q, next, active, ignore)) {
          why = "a collision (" + collisionText(next, active, ignore) + ")";
        } else {
          q = next;
          path.push_back(q);
          ++done;
          continue;
        }
      }
      fail.fraction = static_cast<double>(done) / total;
      std::ostringstream os;
      os << "straight line to waypoint " << w + 1 << " of " << req.waypoints.size()
         << " blocked by " << why << " after " << static_cast<int>(100 * fail.fraction)
         << "% of the path";
      return remember(error(os.str()));
    }
    from = to;
  }
  // The IK points of a straight line: corners of a hair, rounded within the tolerance alone (the
  // tool keeps to its line).
  return remember(finish(path, active, t0, ignore, kArcTolerance));
}

}  // namespace dual_arm_htn

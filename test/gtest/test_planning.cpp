// Collision checking, time parameterisation and planning on the puzzle scene.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "dual_arm_htn/motion_planner.h"
#include "dual_arm_htn/puzzle_shapes.h"

using namespace dual_arm_htn;

namespace {

const double kDenseStep = 0.01;  // m: largest point travel between two states of the dense re-check

std::string readUrdf() {
  std::ifstream f(DUAL_ARM_URDF);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

PlannerConfig testConfig() {
  PlannerConfig c;
  const Vector7 home = (Vector7() << 0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0).finished();  // world.yaml
  c.home = {home, home};
  c.seed = 42;
  return c;
}

// Ten pieces on the picker's half of the table (y > 0), as a scenario lays them out.
std::vector<PieceObject> puzzlePieces() {
  std::vector<PieceObject> out;
  for (int i = 0; i < 10; ++i) {
    PieceObject p;
    p.id = std::to_string(i);
    p.radius = 0.03;
    p.height = 0.03;
    p.pose.translation() = Eigen::Vector3d(0.25 + 0.12 * (i % 5), 0.08 + 0.15 * (i / 5), 0.70);
    out.push_back(p);
  }
  return out;
}

class Planning : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    planner_ = new MotionPlanner(readUrdf(), testConfig());
    planner_->updateScene(puzzlePieces(), nullptr);
  }
  static void TearDownTestSuite() { delete planner_; }

  // A random configuration that keeps the planning clearance.
  Vector14 randomValid(std::mt19937& rng, int active, const Vector14& base) {
    const RobotModel& m = planner_->model();
    for (;;) {
      Vector14 q = base;
      for (int j = 0; j < kAllJoints; ++j)
        if (active & (1 << (j / kArmJoints)))
          q[j] = std::uniform_real_distribution<double>(m.lower()[j], m.upper()[j])(rng);
      if (planner_->stateValid(q, kActiveBoth, false)) return q;
    }
  }

  // The dense re-check: every state at most kDenseStep of point travel apart along each segment
  // is checked against the exact geometry, every pair (both arms, static set-up, pieces).
  bool denseFree(const std::vector<Eigen::VectorXd>& path, int offset, const Vector14& base,
                 std::string* where) {
    const Vector14 reach = planner_->scene().reach();
    for (size_t i = 1; i < path.size(); ++i) {
      Vector14 a = base, b = base;
      a.segment(offset, path[i].size()) = path[i - 1];
      b.segment(offset, path[i].size()) = path[i];
      const double travel = (b - a).cwiseAbs().cwiseProduct(reach).sum();
      const int n = std::max(1, static_cast<int>(std::ceil(travel / kDenseStep)));
      for (int k = 0; k <= n; ++k) {
        const Vector14 q = a + (b - a) * (static_cast<double>(k) / n);
        std::vector<std::string> contacts;
        if (planner_->scene().inCollision(q, 0, kActiveBoth, false, &contacts)) {
          *where = "segment " + std::to_string(i) + ": " + contacts.front();
          return false;
        }
      }
    }
    return true;
  }

  // A start and goal whose straight joint line makes the arms hit each other (so the planner has
  // to search); false if none was found.
  bool armsCrossing(std::mt19937& rng, Vector14* s, Vector14* g) {
    Vector14 home;
    home << planner_->config().home[0], planner_->config().home[1];
    for (int i = 0; i < 20000; ++i) {
      *s = randomValid(rng, kActiveBoth, home);
      *g = randomValid(rng, kActiveBoth, home);
      for (int k = 1; k < 50; ++k) {
        std::vector<std::string> contacts;
        const Vector14 q = *s + (*g - *s) * (k / 50.0);
        if (!planner_->scene().inCollision(q, 0, kActiveBoth, false, &contacts)) continue;
        const std::string& c = contacts.front();
        if (c.find("picker_") != std::string::npos && c.find("catcher_") != std::string::npos)
          return true;
        break;  // blocked by something else first
      }
    }
    return false;
  }

  static MotionPlanner* planner_;
};
MotionPlanner* Planning::planner_ = nullptr;

std::vector<double> vec(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

// A dual-arm request from s to g with a generous time limit.
PlanRequest bothRequest(const Vector14& s, const Vector14& g) {
  PlanRequest r;
  r.arm = "both";
  r.start = vec(s);
  r.goal = vec(g);
  r.time_limit = 5.0;
  return r;
}

TEST(PuzzleShapes, EnclosingRadii) {
  EXPECT_NEAR(footprintRadius(footprint("regular", {6, 0.026, 0.0})), 0.026, 1e-9);
  EXPECT_NEAR(footprintRadius(footprint("star", {8, 0.028, 0.021})), 0.028, 1e-9);
  EXPECT_NEAR(footprintRadius(footprint("ellipse", {0.030, 0.019})), 0.030, 1e-9);
  // A quarter disc of radius 0.042 about its centroid: the arc's ends are farthest.
  const double r = footprintRadius(footprint("sector", {0.042, 90.0}));
  EXPECT_GT(r, 0.028);
  EXPECT_LT(r, 0.042);
  EXPECT_THROW(footprint("blob", {1.0}), std::invalid_argument);
}

TEST_F(Planning, HomeIsFreeAndArmsTouchingAreReported) {
  StateCheckResult r = planner_->checkState({}, {});
  ASSERT_TRUE(r.success) << r.error;
  EXPECT_FALSE(r.in_collision) << (r.contacts.empty() ? "" : r.contacts.front());
  // Both arms stretched horizontally towards each other over the table: the tools meet.
  const std::vector<double> reach = {0.0, 1.45, 0.0, 0.1, 0.0, 0.0, 0.0};
  r = planner_->checkState(reach, reach);
  ASSERT_TRUE(r.success);
  EXPECT_TRUE(r.in_collision);
  bool arm_arm = false;
  for (const auto& c : r.contacts)
    arm_arm = arm_arm ||
              (c.find("picker_") != std::string::npos && c.find("catcher_") != std::string::npos);
  EXPECT_TRUE(arm_arm);
}

TEST_F(Planning, BadRequestsFailWithClearErrors) {
  PlanRequest r;
  r.arm = "left";
  r.start = std::vector<double>(7, 0.0);
  r.goal = r.start;
  EXPECT_NE(planner_->plan(r).error.find("unknown arm"), std::string::npos);
  r.arm = "picker";
  r.start = std::vector<double>(6, 0.0);
  EXPECT_NE(planner_->plan(r).error.find("expected 7"), std::string::npos);
  r.start = {0.0, -1.9, 0.0, 2.9, 0.0, 0.0, NAN};
  EXPECT_NE(planner_->plan(r).error.find("finite"), std::string::npos);
  r.start = {0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 9.0};
  EXPECT_NE(planner_->plan(r).error.find("outside its limits"), std::string::npos);
  r.start = {0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0};
  r.goal = r.start;
  r.time_limit = -1.0;
  EXPECT_NE(planner_->plan(r).error.find("time_limit"), std::string::npos);
  r.time_limit = 0.0;
  r.goal = {0.0, 1.45, 0.0, 0.1, 0.0, 0.0, 0.0};  // into the catcher's arm? no: into the table
  r.other = {0.0, 1.45, 0.0, 0.1, 0.0, 0.0, 0.0};
  const TrajectoryResult g = planner_->plan(r);
  EXPECT_FALSE(g.success);
  EXPECT_NE(g.error.find("goal in collision: "), std::string::npos) << g.error;
  EXPECT_NE(g.error.find("catcher_"), std::string::npos) << g.error;
  r.other.clear();
  r.goal.clear();
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 1.0);
  r.goal_poses = {far};
  EXPECT_NE(planner_->plan(r).error.find("out of reach"), std::string::npos);
  const IkResult ik = planner_->computeIk("picker", far, {}, 0.0, false, {});
  EXPECT_FALSE(ik.success);
  EXPECT_FALSE(planner_->checkState({1.0}, {}).success);
  CartesianRequest c;
  c.arm = "both";
  c.start = std::vector<double>(7, 0.0);
  c.waypoints = {far};
  EXPECT_NE(planner_->planCartesian(c).error.find("unknown arm"), std::string::npos);
}

TEST_F(Planning, RandomSingleArmQueriesGiveCollisionFreePaths) {
  std::mt19937 rng(11);
  Vector14 home;
  home << planner_->config().home[0], planner_->config().home[1];
  int ok = 0;
  const int n = 100;
  for (int i = 0; i < n; ++i) {
    const int arm = i % 2;
    const int active = arm == kPicker ? kActivePicker : kActiveCatcher;
    const Vector14 s = randomValid(rng, active, home), g = randomValid(rng, active, home);
    PlanRequest r;
    r.arm = armName(arm);
    r.start = vec(s.segment(arm * 7, 7));
    r.goal = vec(g.segment(arm * 7, 7));
    r.time_limit = 2.0;
    const TrajectoryResult res = planner_->plan(r);
    if (!res.success) continue;
    ++ok;
    std::string where;
    EXPECT_TRUE(denseFree(res.path, arm * 7, home, &where)) << where;
    // The points sent lie on the rounded corners: the path the arm follows keeps clear too.
    EXPECT_TRUE(denseFree(res.trajectory.q, arm * 7, home, &where)) << "rounded: " << where;
    EXPECT_LT((res.path.front() - s.segment(arm * 7, 7)).norm(), 1e-12);
    EXPECT_LT((res.path.back() - g.segment(arm * 7, 7)).norm(), 1e-12);
    EXPECT_GT(res.duration, 0.0);
  }
  EXPECT_GE(ok, 98);
}

TEST_F(Planning, RandomDualArmQueriesGiveCollisionFreePaths) {
  std::mt19937 rng(12);
  Vector14 home;
  home << planner_->config().home[0], planner_->config().home[1];
  int ok = 0;
  for (int i = 0; i < 100; ++i) {
    const Vector14 s = randomValid(rng, kActiveBoth, home), g = randomValid(rng, kActiveBoth, home);
    PlanRequest r;
    r.arm = "both";
    r.start = vec(s);
    r.goal = vec(g);
    r.time_limit = 3.0;
    const TrajectoryResult res = planner_->plan(r);
    if (!res.success) continue;
    ++ok;
    std::string where;
    EXPECT_TRUE(denseFree(res.path, 0, home, &where)) << where;
    EXPECT_TRUE(denseFree(res.trajectory.q, 0, home, &where)) << "rounded: " << where;
    EXPECT_EQ(res.joint_names.size(), 14u);
  }
  EXPECT_GE(ok, 98);
}

TEST_F(Planning, DualArmGoalBehindTheOtherArmIsPlannedAround) {
  std::mt19937 rng(13);
  Vector14 home;
  home << planner_->config().home[0], planner_->config().home[1];
  Vector14 s, g;
  ASSERT_TRUE(armsCrossing(rng, &s, &g));
  ASSERT_FALSE(planner_->segmentFree(s, g, kActiveBoth, false));
  const TrajectoryResult res = planner_->plan(bothRequest(s, g));
  ASSERT_TRUE(res.success) << res.error;
  EXPECT_GT(res.path.size(), 2u);
  std::string where;
  EXPECT_TRUE(denseFree(res.path, 0, home, &where)) << where;
  EXPECT_TRUE(denseFree(res.trajectory.q, 0, home, &where)) << "rounded: " << where;
}

TEST_F(Planning, ASearchedQueryGetsTheSamePathWhateverCameBeforeIt) {
  std::mt19937 rng(14);
  Vector14 s, g;
  ASSERT_TRUE(armsCrossing(rng, &s, &g));
  const PlanRequest r = bothRequest(s, g);
  const TrajectoryResult a = planner_->plan(r);
  ASSERT_TRUE(a.success) << a.error;
  ASSERT_GT(a.path.size(), 2u);  // searched, not the straight line
  // Other searches in between, and a new scene version with the same pieces (no cache hit).
  for (int i = 0; i < 3; ++i) {
    Vector14 s2, g2;
    ASSERT_TRUE(armsCrossing(rng, &s2, &g2));
    planner_->plan(bothRequest(s2, g2));
  }
  planner_->updateScene(puzzlePieces(), nullptr);
  const TrajectoryResult b = planner_->plan(r);
  ASSERT_TRUE(b.success) << b.error;
  EXPECT_FALSE(b.cached);
  ASSERT_EQ(a.path.size(), b.path.size());
  for (size_t i = 0; i < a.path.size(); ++i) EXPECT_EQ(a.path[i], b.path[i]) << "waypoint " << i;
  EXPECT_DOUBLE_EQ(a.duration, b.duration);
  // Another base seed searches differently: the seed is what makes a sampled path (these
  // planners try no way through a point towards home, which needs no seed).
  PlannerConfig c = testConfig();
  c.via_fractions.clear();
  c.staggered = false;
  MotionPlanner one(readUrdf(), c);
  c.seed = 43;
  MotionPlanner other(readUrdf(), c);
  one.updateScene(puzzlePieces(), nullptr);
  other.updateScene(puzzlePieces(), nullptr);
  const TrajectoryResult e = one.plan(r), d = other.plan(r);
  ASSERT_TRUE(e.success) << e.error;
  ASSERT_TRUE(d.success) << d.error;
  EXPECT_TRUE(d.path.size() != e.path.size() || d.path[1] != e.path[1]);
}

TEST_F(Planning, AWayOutAndBackIsAnsweredWhenFasterThanTheSampledPath) {
  std::mt19937 rng(15);
  Vector14 home;
  home << planner_->config().home[0], planner_->config().home[1];
  PlannerConfig c = testConfig();
  c.staggered = false;  // the ways out and back and the sampled paths alone
  MotionPlanner with_via(readUrdf(), c);
  with_via.updateScene(puzzlePieces(), nullptr);
  c.via_fractions.clear();
  MotionPlanner sampled_only(readUrdf(), c);
  sampled_only.updateScene(puzzlePieces(), nullptr);
  int faster = 0;
  for (int i = 0; i < 8; ++i) {
    Vector14 s, g;
    ASSERT_TRUE(armsCrossing(rng, &s, &g));
    const TrajectoryResult res = with_via.plan(bothRequest(s, g));
    const TrajectoryResult alt = sampled_only.plan(bothRequest(s, g));
    ASSERT_TRUE(res.success) << res.error;
    ASSERT_TRUE(alt.success) << alt.error;
    EXPECT_LE(res.duration, alt.duration + 1e-9) << i;
    if (res.duration < alt.duration - 1e-9) {
      ++faster;
      ASSERT_EQ(res.path.size(), 3u);  // start, the point towards home, goal
      const Vector14 via = res.path[1];
      EXPECT_TRUE(((via - s).normalized() - (home - s).normalized()).norm() < 1e-9 ||
                  ((via - g).normalized() - (home - g).normalized()).norm() < 1e-9);
    }
    std::string where;
    EXPECT_TRUE(denseFree(res.path, 0, home, &where)) << where;
    EXPECT_TRUE(denseFree(res.trajectory.q, 0, home, &where)) << "rounded: " << where;
  }
  EXPECT_GE(faster, 1);
}

// The least time of any path from s to g: the slowest joint's own rest-to-rest time.
double restToRestBound(const Vector14& s, const Vector14& g, const PlannerConfig& c) {
  double t = 0.0;
  for (int j = 0; j < kAllJoints; ++j)
    t = std::max(t, restToRestTime(g[j] - s[j], c.max_velocity[j], c.max_acceleration[j]));
  return t;
}

TEST_F(Planning, MovesWhoseStraightLineCollidesOftenTakeTheLeastTimePossible) {
  // Dual-arm moves whose straight line makes the arms hit each other: when a staggered move
  // (each joint its own fastest move, sooner or later) is free, it is answered, and no path can
  // be faster; a way out and back or a sampled path is slower than that bound.
  std::mt19937 rng(16);
  Vector14 home;
  home << planner_->config().home[0], planner_->config().home[1];
  int at_bound = 0;
  const int n = 12;
  for (int i = 0; i < n; ++i) {
    Vector14 s, g;
    ASSERT_TRUE(armsCrossing(rng, &s, &g));
    ASSERT_FALSE(planner_->segmentFree(s, g, kActiveBoth, false));
    const TrajectoryResult res = planner_->plan(bothRequest(s, g));
    ASSERT_TRUE(res.success) << res.error;
    const double bound = restToRestBound(s, g, planner_->config());
    EXPECT_GE(res.duration, bound - 1e-9);
    if (res.duration <= bound + 1e-6) ++at_bound;
    std::string where;
    EXPECT_TRUE(denseFree(res.path, 0, home, &where)) << i << " " << where;
    EXPECT_TRUE(denseFree(res.trajectory.q, 0, home, &where)) << i << " points: " << where;
    EXPECT_LT((res.trajectory.q.back() - g).norm(), 1e-12);
  }
  EXPECT_GE(at_bound, n / 2);
}

TEST_F(Planning, TwoArmMovesPastTheSphereTakeTheLeastTimePossible) {
  // Moves of the puzzle (from the picker over the table to a pre-grasp while the catcher turns
  // the sphere to a cavity) whose straight line, and every staggered move within the box between
  // start and goal, takes the picker's hand through the sphere: a staggered way out and back (the
  // picker's shoulder and elbow, or one arm alone, away towards home) passes it within 1 % of the
  // least time any path can take.
  const std::vector<std::pair<std::vector<double>, std::vector<double>>> moves{
      {{0, 0.865043, 0, 0.767158, 0, 1.50937, 1.5708, -0.534082, 1.33883, 1.07734, 1.94016,
        -0.0680999, -1.36629, 2.75025},
       {0.187286, 1.0938, 0, 2.14675, 0, -0.0989566, 1.31761, -0.48655, 1.65553, 1.07734, 1.5832,
        -0.901748, -1.59356, 2.20899}},
      {{0, 0.865043, 0, 0.767158, 0, 1.50937, 1.5708, -0.488109, 1.65844, 1.08281, 1.58323,
        -0.904977, -1.58906, -0.307858},
       {-0.215934, 1.14858, 0, 1.70448, 0, 0.288539, 0.559187, -0.535796, 1.34196, 1.08281, 1.94016,
        -0.0685572, -1.36589, 1.48766}},
      {{0, 0.865043, 0, 0.767158, 0, 1.50937, 1.5708, -0.432883, 1.20486, 0.812108, 1.94016,
        -3.19524, 1.38341, -0.107701},
       {0.187964, 1.09151, 0, 2.14229, 0, -0.0922009, 1.27922, -0.48577, 1.65409, 1.07461, 1.5832,
        -4.0417, 1.59577, -0.930847}},
      {{0, 0.865043, 0, 0.767158, 0, 1.50937, 1.5708, -0.489642, 1.66134, 1.08828, 1.58323,
        -0.908238, -1.58461, -1.56798},
       {-0.233407, 1.11479, 0, 1.89392, 0, 0.132878, 0.984859, -0.489632, 1.66132, 1.08828, 1.5832,
        -0.908286, -1.58468, -2.82453}},
  };
  Vector14 home;
  home << planner_->config().home[0], planner_->config().home[1];
  for (size_t i = 0; i < moves.size(); ++i) {
    const Vector14 s = Eigen::Map<const Vector14>(moves[i].first.data());
    const Vector14 g = Eigen::Map<const Vector14>(moves[i].second.data());
    ASSERT_FALSE(planner_->segmentFree(s, g, kActiveBoth, false)) << i;
    const TrajectoryResult res = planner_->plan(bothRequest(s, g));
    ASSERT_TRUE(res.success) << i << " " << res.error;
    const double bound = restToRestBound(s, g, planner_->config());
    EXPECT_LE(res.duration, (1.0 + kNearBound) * bound + 1e-9) << i << " bound " << bound;
    std::string where;
    EXPECT_TRUE(denseFree(res.trajectory.q, 0, home, &where)) << i << " points: " << where;
    EXPECT_LT((res.trajectory.q.back() - g).norm(), 1e-12);
  }
}

TEST_F(Planning, RepeatedQueriesComeFromTheCacheUntilTheSceneChanges) {
  PlanRequest r;
  r.arm = "catcher";
  r.start = vec(planner_->config().home[1]);
  r.goal = {0.5, -1.0, 0.2, 2.0, 0.1, 0.3, 0.0};
  const TrajectoryResult a = planner_->plan(r);
  ASSERT_TRUE(a.success) << a.error;
  EXPECT_FALSE(a.cached);
  const TrajectoryResult b = planner_->plan(r);
  EXPECT_TRUE(b.cached);
  EXPECT_DOUBLE_EQ(a.duration, b.duration);
  planner_->updateScene(puzzlePieces(), nullptr);
  EXPECT_FALSE(planner_->plan(r).cached);
}

TEST_F(Planning, GoalPoseAndStraightDownCartesianMove) {
  // Pre-grasp 0.10 m above a piece, tool pointing down, then straight down to the grasp height.
  Eigen::Isometry3d pre = Eigen::Isometry3d::Identity();
  pre.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  pre.translation() = Eigen::Vector3d(0.5, 0.2, 0.715 + 0.10);
  PlanRequest r;
  r.arm = "picker";
  r.start = vec(planner_->config().home[0]);
  r.goal_poses = {pre};
  const TrajectoryResult m = planner_->plan(r);
  ASSERT_TRUE(m.success) << m.error;
  Vector7 at = m.path.back();
  double ep, er;
  planner_->kinematics(kPicker).error(at, pre, &ep, &er);
  EXPECT_LT(ep, 1e-4);
  Eigen::Isometry3d grasp = pre;
  grasp.translation().z() -= 0.10;
  CartesianRequest c;
  c.arm = "picker";
  c.start = vec(at);
  c.waypoints = {grasp, pre};
  c.check_collisions = false;
  const TrajectoryResult line = planner_->planCartesian(c);
  ASSERT_TRUE(line.success) << line.error;
  EXPECT_DOUBLE_EQ(line.fraction, 1.0);
  for (const auto& q : line.path) {  // on the vertical line through the piece
    const Eigen::Vector3d p = planner_->kinematics(kPicker).forward(q).translation();
    EXPECT_NEAR(p.x(), 0.5, 1e-3);
    EXPECT_NEAR(p.y(), 0.2, 1e-3);
  }
  // Through the table: blocked, with the share achieved.
  Eigen::Isometry3d below = pre;
  below.translation().z() = 0.60;
  c.waypoints = {below};
  c.check_collisions = true;
  const TrajectoryResult blocked = planner_->planCartesian(c);
  EXPECT_FALSE(blocked.success);
  EXPECT_GT(blocked.fraction, 0.0);
  EXPECT_LT(blocked.fraction, 1.0);
  EXPECT_NE(blocked.error.find("collision"), std::string::npos) << blocked.error;
}

}  // namespace

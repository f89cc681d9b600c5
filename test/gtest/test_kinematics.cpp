// Forward and inverse kinematics of the WAM chains against hand-computed poses and round trips.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "dual_arm_htn/collision.h"
#include "dual_arm_htn/kinematics.h"
#include "dual_arm_htn/motion_planner.h"
#include "dual_arm_htn/robot_model.h"

using namespace dual_arm_htn;

namespace {

const double kPositionTolerance = 1e-4;     // m
const double kOrientationTolerance = 1e-3;  // rad

std::string readUrdf() {
  std::ifstream f(DUAL_ARM_URDF);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The WAM's DH table (Barrett's manual; a, alpha, d per joint), mounted as in config/world.yaml.
Eigen::Isometry3d dhForward(const Vector7& q, const Eigen::Vector3d& mount, double yaw,
                            double tool) {
  const double a[7] = {0, 0, 0.045, -0.045, 0, 0, 0};
  const double alpha[7] = {-M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, 0};
  const double d[7] = {0, 0, 0.55, 0, 0.3, 0, 0.06};
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(mount);
  t.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  t.translate(Eigen::Vector3d(0, 0, 0.346));
  for (int i = 0; i < 7; ++i) {
    t.rotate(Eigen::AngleAxisd(q[i], Eigen::Vector3d::UnitZ()));
    t.translate(Eigen::Vector3d(a[i], 0, d[i]));
    t.rotate(Eigen::AngleAxisd(alpha[i], Eigen::Vector3d::UnitX()));
  }
  t.translate(Eigen::Vector3d(0, 0, tool));
  return t;
}

class Kinematics : public ::testing::Test {
 protected:
  Kinematics() : model_(readUrdf()) {}
  RobotModel model_;
};

TEST_F(Kinematics, ZeroConfigurationPointsStraightUp) {
  ArmKinematics picker(model_, kPicker, "world", "picker_tool");
  const Eigen::Isometry3d t = picker.forward(Vector7::Zero());
  // Mount (0.5, 0.8, 0.7) + shoulder 0.346 + upper arm 0.55 + forearm 0.3 + wrist 0.06 + tool 0.12.
  EXPECT_NEAR(t.translation().x(), 0.5, 1e-6);
  EXPECT_NEAR(t.translation().y(), 0.8, 1e-6);
  EXPECT_NEAR(t.translation().z(), 0.7 + 0.346 + 0.55 + 0.3 + 0.06 + 0.12, 1e-6);
  EXPECT_NEAR(t.linear().col(2).z(), 1.0, 1e-6);
  ArmKinematics catcher(model_, kCatcher, "catcher_base_link", "catcher_tool");
  const Eigen::Isometry3d c = catcher.forward(Vector7::Zero());
  EXPECT_NEAR(c.translation().y(), -0.8, 1e-6);
  EXPECT_NEAR(c.translation().z(), 0.7 + 0.346 + 0.55 + 0.3 + 0.06 + 0.20, 1e-6);
}

TEST_F(Kinematics, ElbowAtRightAngleReachesForward) {
  // J4 = pi/2 folds the forearm forward, along the base x axis, which points to world -y for the
  // picker: the wrist is 0.3 m ahead of the elbow, less the 0.045 m offsets.
  ArmKinematics picker(model_, kPicker, "world", "picker_tool");
  Vector7 q = Vector7::Zero();
  q[3] = M_PI / 2;
  const Eigen::Isometry3d t = picker.forward(q);
  EXPECT_NEAR(t.translation().x(), 0.5, 1e-6);
  EXPECT_NEAR(t.translation().y(), 0.8 - (0.045 + 0.3 + 0.06 + 0.12), 1e-6);
  EXPECT_NEAR(t.translation().z(), 0.7 + 0.346 + 0.55 + 0.045, 1e-6);
}

TEST_F(Kinematics, MatchesTheDhTableEverywhere) {
  std::mt19937 rng(1);
  for (int arm = 0; arm < 2; ++arm) {
    ArmKinematics k(model_, arm, "world", arm == kPicker ? "picker_tool" : "catcher_tool");
    const Eigen::Vector3d mount(0.5, arm == kPicker ? 0.8 : -0.8, 0.7);
    const double yaw = arm == kPicker ? -M_PI / 2 : M_PI / 2;
    for (int i = 0; i < 200; ++i) {
      Vector7 q;
      for (int j = 0; j < 7; ++j)
        q[j] = std::uniform_real_distribution<double>(k.lower()[j], k.upper()[j])(rng);
      const Eigen::Isometry3d a = k.forward(q),
                              b = dhForward(q, mount, yaw, arm == kPicker ? 0.12 : 0.20);
      ASSERT_LT((a.translation() - b.translation()).norm(), 1e-5);
      ASSERT_LT(Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle(), 1e-5);
    }
  }
}

TEST_F(Kinematics, ClosedFormIsUsedOnTheWam) {
  ArmKinematics k(model_, kPicker, "world", "picker_tool");
  EXPECT_TRUE(k.hasClosedForm());
  // Every closed-form solution for the true J3 reproduces the pose, and one is the original q.
  std::mt19937 rng(2);
  for (int i = 0; i < 100; ++i) {
    Vector7 q;
    for (int j = 0; j < 7; ++j)
      q[j] = std::uniform_real_distribution<double>(k.lower()[j], k.upper()[j])(rng);
    std::vector<Vector7> sols;
    ASSERT_TRUE(k.closedForm(k.forward(q), q[2], &sols));
    ASSERT_FALSE(sols.empty());
    double nearest = 1e9;
    for (Vector7 s : sols) {
      double ep, er;
      k.error(s, k.forward(q), &ep, &er);
      EXPECT_LT(ep, 1e-4);  // before polishing: the URDF's rounded angles cost up to ~3e-5
      EXPECT_LT(er, 1e-4);
      if (k.wrapToLimits(&s, q)) nearest = std::min(nearest, (s - q).norm());
    }
    EXPECT_LT(nearest, 5e-3);  // near-singular poses amplify the unpolished error
  }
}

TEST_F(Kinematics, RoundTripOnRandomCollisionFreeConfigurations) {
  CollisionScene scene(model_, {0.0, 0.004}, PlannerConfig().allowed_pairs);
  const Vector7 home = (Vector7() << 0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0).finished();  // world.yaml
  std::mt19937 rng(3);
  for (int arm = 0; arm < 2; ++arm) {
    ArmKinematics k(model_, arm, arm == kPicker ? "world" : "catcher_base_link",
                    arm == kPicker ? "picker_tool" : "catcher_tool");
    int solved = 0, trials = 0;
    while (trials < 1000) {
      Vector7 q, seed;
      for (int j = 0; j < 7; ++j) {
        q[j] = std::uniform_real_distribution<double>(k.lower()[j], k.upper()[j])(rng);
        seed[j] = std::uniform_real_distribution<double>(k.lower()[j], k.upper()[j])(rng);
      }
      Vector14 full;
      if (arm == kPicker)
        full << q, home;
      else
        full << home, q;
      if (scene.inCollision(full, 0)) continue;
      ++trials;
      const Eigen::Isometry3d pose = k.forward(q);
      IkOptions opt;
      opt.timeout = 0.05;
      const IkResult r = k.solve(pose, seed, opt);
      if (!r.success) continue;
      double ep, er;
      k.error(r.q, pose, &ep, &er);
      EXPECT_LE(ep, kPositionTolerance);
      EXPECT_LE(er, kOrientationTolerance);
      for (int j = 0; j < 7; ++j) {
        EXPECT_GE(r.q[j], k.lower()[j]);
        EXPECT_LE(r.q[j], k.upper()[j]);
      }
      ++solved;
    }
    EXPECT_GE(solved, 995) << armName(arm);
  }
}

TEST_F(Kinematics, SolutionNearestTheSeedIsTheSeedItself) {
  ArmKinematics k(model_, kPicker, "world", "picker_tool");
  const Vector7 q = (Vector7() << 0.3, 0.5, -0.4, 1.6, 0.2, -0.7, 0.9).finished();
  const IkResult r = k.solve(k.forward(q), q, IkOptions());
  ASSERT_TRUE(r.success);
  EXPECT_LT((r.q - q).norm(), 1e-5);
  EXPECT_TRUE(r.analytic);
}

TEST_F(Kinematics, UnreachablePoseFailsClearly) {
  ArmKinematics k(model_, kPicker, "world", "picker_tool");
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 1.0);
  const IkResult r = k.solve(far, Vector7::Zero(), IkOptions());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.error.find("out of reach"), std::string::npos) << r.error;
}

TEST_F(Kinematics, AcceptTestRejectsSolutions) {
  ArmKinematics k(model_, kPicker, "world", "picker_tool");
  const Vector7 q = (Vector7() << 0.3, 0.5, -0.4, 1.6, 0.2, -0.7, 0.9).finished();
  IkOptions opt;
  opt.accept = [](const Vector7& s) { return s[2] > 1.0; };  // forces another J3
  opt.timeout = 0.05;
  const IkResult r = k.solve(k.forward(q), q, opt);
  ASSERT_TRUE(r.success);
  EXPECT_GT(r.q[2], 1.0);
}

}  // namespace

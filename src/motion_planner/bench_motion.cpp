// Benchmark of the motion planner core on the puzzle scene (fixed seeds): IK under TRAC-IK's own
// protocol, single- and dual-arm planning of random queries, collision checks per second. Prints
// one JSON line. Usage: bench_motion URDF [ik_samples] [plan_queries]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "dual_arm_htn/motion_planner.h"

using namespace dual_arm_htn;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

std::vector<double> vec(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_motion URDF [ik_samples] [plan_queries]\n");
    return 2;
  }
  std::ifstream f(argv[1]);
  if (!f) {
    std::fprintf(stderr, "cannot read %s\n", argv[1]);
    return 2;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  const int n_ik = argc > 2 ? std::atoi(argv[2]) : 10000;
  const int n_plan = argc > 3 ? std::atoi(argv[3]) : 200;

  PlannerConfig cfg;
  const Vector7 home = (Vector7() << 0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0).finished();  // world.yaml
  cfg.home = {home, home};
  cfg.seed = 1;
  MotionPlanner mp(ss.str(), cfg);
  // The puzzle scene: ten pieces on the picker's half of the table.
  std::vector<PieceObject> pieces;
  for (int i = 0; i < 10; ++i) {
    PieceObject p;
    p.id = std::to_string(i);
    p.radius = 0.03;
    p.height = 0.03;
    p.pose.translation() = Eigen::Vector3d(0.25 + 0.12 * (i % 5), 0.08 + 0.15 * (i / 5), 0.70);
    pieces.push_back(p);
  }
  mp.updateScene(pieces, nullptr);

  // IK, TRAC-IK's protocol: random q within limits -> FK -> IK seeded at mid-range, 5 ms, 1e-5.
  ArmKinematics& kin = mp.kinematics(kPicker);
  std::mt19937 rng(2024);
  std::vector<double> ik_ms;
  int ik_ok = 0;
  IkOptions opt;
  opt.timeout = 0.005;
  opt.position_tolerance = opt.orientation_tolerance = 1e-5;
  const Vector7 mid = 0.5 * (kin.lower() + kin.upper());
  for (int i = 0; i < n_ik; ++i) {
    Vector7 q;
    for (int j = 0; j < 7; ++j)
      q[j] = std::uniform_real_distribution<double>(kin.lower()[j], kin.upper()[j])(rng);
    const Eigen::Isometry3d pose = kin.forward(q);
    const double t0 = now();
    const IkResult r = kin.solve(pose, mid, opt);
    ik_ms.push_back(1e3 * (now() - t0));
    ik_ok += r.success;
  }

  // Planning: random collision-free start/goal pairs, time parameterisation included.
  Vector14 base;
  base << home, home;
  auto random_valid = [&](int active) {
    for (;;) {
      Vector14 q = base;
      for (int j = 0; j < kAllJoints; ++j)
        if (active & (1 << (j / kArmJoints)))
          q[j] = std::uniform_real_distribution<double>(mp.model().lower()[j],
                                                        mp.model().upper()[j])(rng);
      if (mp.stateValid(q, kActiveBoth, false)) return q;
    }
  };
  std::vector<double> one_ms, both_ms;
  int ok = 0, total = 0, straight = 0;
  for (int i = 0; i < n_plan; ++i) {
    const int arm = i % 2;
    const int active = arm == kPicker ? kActivePicker : kActiveCatcher;
    const Vector14 s = random_valid(active), g = random_valid(active);
    PlanRequest r;
    r.arm = armName(arm);
    r.start = vec(s.segment(arm * 7, 7));
    r.goal = vec(g.segment(arm * 7, 7));
    r.time_limit = 1.0;
    const double t0 = now();
    const TrajectoryResult res = mp.plan(r);
    one_ms.push_back(1e3 * (now() - t0));
    ok += res.success;
    straight += res.success && res.path.size() == 2;
    ++total;
  }
  for (int i = 0; i < n_plan / 2; ++i) {
    const Vector14 s = random_valid(kActiveBoth), g = random_valid(kActiveBoth);
    PlanRequest r;
    r.arm = "both";
    r.start = vec(s);
    r.goal = vec(g);
    r.time_limit = 2.0;
    const double t0 = now();
    const TrajectoryResult res = mp.plan(r);
    both_ms.push_back(1e3 * (now() - t0));
    ok += res.success;
    straight += res.success && res.path.size() == 2;
    ++total;
  }

  // State checks per second: random dual-arm states at the planning clearance.
  std::vector<Vector14> states;
  for (int i = 0; i < 20000; ++i) {
    Vector14 q;
    for (int j = 0; j < kAllJoints; ++j)
      q[j] =
          std::uniform_real_distribution<double>(mp.model().lower()[j], mp.model().upper()[j])(rng);
    states.push_back(q);
  }
  int colliding = 0;
  const double t0 = now();
  for (int rep = 0; rep < 5; ++rep)
    for (const auto& q : states) colliding += !mp.stateValid(q, kActiveBoth, false);
  const double checks_per_s = 5 * states.size() / (now() - t0);

  std::printf(
      "{\"ik_solve_rate\": %.5f, \"ik_mean_ms\": %.5f, \"ik_p95_ms\": %.5f, "
      "\"plan_one_median_ms\": "
      "%.3f, \"plan_one_p95_ms\": %.3f, \"plan_both_median_ms\": %.3f, \"plan_both_p95_ms\": %.3f, "
      "\"plan_success_rate\": %.4f, \"plan_straight_share\": %.3f, \"state_checks_per_s\": %.0f, "
      "\"state_colliding_share\": %.3f, \"ik_samples\": %d, \"plan_queries\": %d}\n",
      static_cast<double>(ik_ok) / n_ik, mean(ik_ms), percentile(ik_ms, 0.95),
      percentile(one_ms, 0.5), percentile(one_ms, 0.95), percentile(both_ms, 0.5),
      percentile(both_ms, 0.95), static_cast<double>(ok) / total,
      static_cast<double>(straight) / std::max(1, ok), checks_per_s,
      static_cast<double>(colliding) / (5 * states.size()), n_ik, total);
  return 0;
}

// The motion planner core: IK, collision checks, OMPL joint-space planning for one arm or both,
// straight-line Cartesian moves, time parameterisation and a cache of repeated queries. No ROS.
#pragma once

#include <ompl/base/Planner.h>
#include <ompl/base/SpaceInformation.h>

#include <array>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "dual_arm_htn/collision.h"
#include "dual_arm_htn/kinematics.h"
#include "dual_arm_htn/robot_model.h"
#include "dual_arm_htn/trajectory.h"

namespace dual_arm_htn {

/**
 * The deviation (rad, joint-space norm) within which a path is taken as its checked polyline:
 * chords within it of an arc check the arc, an arc within it of its corner needs no check. At the
 * WAM's reach (~1.2 m from shoulder to tool) the links move less than 0.3 mm for it, well inside
 * the planning clearance.
 */
constexpr double kArcTolerance = 2.5e-4;

/**
 * Where along the straight line start -> goal (shares of it) the staggered ways out and back turn
 * towards home.
 */
constexpr std::array<double, 5> kStaggeredViaFrom{{0.0, 0.25, 0.5, 0.75, 1.0}};
/** The most staggered ways out and back one query checks (the fastest first). */
constexpr size_t kMaxStaggeredWays = 200;
/**
 * A staggered way this share over the rest-to-rest bound is answered without trying slower kinds
 * of path (straight lines through a via, the sampled path): none can gain more than that.
 */
constexpr double kNearBound = 0.01;

/** Everything the planner is configured with (the node fills it from its parameters). */
struct PlannerConfig {
  std::array<std::string, 2> base_link{{"world", "world"}};
  std::array<std::string, 2> tip_link{{"picker_tool", "catcher_tool"}};
  std::array<Vector7, 2> home{{Vector7::Zero(), Vector7::Zero()}};
  Vector14 max_velocity = Vector14::Constant(1.0);      // rad/s
  Vector14 max_acceleration = Vector14::Constant(1.0);  // rad/s^2
  std::string planner = "RRTConnect";
  double default_time_limit = 1.0;  // s
  double range = 0.0;               // planner step (rad); 0 = OMPL's default
  // Clearance (m) every planned state keeps: states are checked with every primitive inflated by
  // it, and a planned segment never comes closer than it to anything.
  double clearance = 0.004;
  // Link pairs never checked beyond the automatic ones (see config/motion_planner.yaml).
  std::vector<std::pair<std::string, std::string>> allowed_pairs{
      {"picker_link_1", "picker_link_3"}, {"catcher_link_1", "catcher_link_3"}};
  double resample_step = 0.05;  // rad between trajectory points
  // The most (rad) a sampled path's corner is cut by the arc that rounds it (less where the arc
  // would not keep the clearance).
  double blend_deviation = 1.0;
  // A query whose straight line collides also tries the two straight lines through the point
  // these shares of the way from the start (and from the goal) towards home.
  std::vector<double> via_fractions{0.3};
  // A query whose straight line collides first tries a few staggered moves (every joint its own
  // fastest move, some sooner, some later: trajectory.h staggered()); a free one is answered.
  bool staggered = true;
  // ... and then staggered ways out and back through points these shares of the way towards home
  // from points along the line (staggeredWay()); the fastest free.
  std::vector<double> staggered_via_fractions{0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7};
  double cartesian_step = 0.01;      // m between IK points of a straight line
  double cartesian_rot_step = 0.05;  // rad between IK points when the tool turns
  double cartesian_max_joint_step =
      0.2;                    // rad: a larger change of a joint between points is a jump
  double ik_timeout = 0.005;  // s
  size_t cache_size = 20000;  // entries; the cache is emptied when full
  unsigned int seed = 0;      // OMPL's random seed; 0 = OMPL's own
};

/** A motion/plan query. */
struct PlanRequest {
  std::string arm;                            // picker | catcher | both
  std::vector<double> start;                  // 7 or 14 (picker first)
  std::vector<double> goal;                   // same size as start, or empty for goal_poses
  std::vector<Eigen::Isometry3d> goal_poses;  // 1 (one arm) or 2 (both: picker, catcher)
  std::vector<double> other;                  // one arm: the other's 7 joints; empty = its home
  double time_limit = 0.0;                    // s; 0 = default
};

/** A motion/plan_cartesian query. */
struct CartesianRequest {
  std::string arm;
  std::vector<double> start;
  std::vector<Eigen::Isometry3d> waypoints;
  std::vector<double> other;
  double max_step = 0.0;         // m; 0 = default
  bool check_collisions = true;  // false: pieces (on the table and held) are ignored
};

/** The answer to a planning query. */
struct TrajectoryResult {
  bool success = false;
  std::string error;
  std::vector<std::string> joint_names;
  std::vector<Eigen::VectorXd> path;  // geometric waypoints (the active joints)
  TimedPath trajectory;
  double duration = 0.0;       // s of motion
  double planning_time = 0.0;  // wall s
  double fraction = 0.0;       // Cartesian: share of the line achieved
  bool cached = false;
};

/** The answer to motion/check_state. */
struct StateCheckResult {
  bool success = false;
  std::string error;
  bool in_collision = false;
  std::vector<std::string> contacts;
};

/**
 * One planner object per node. Not thread-safe: callers serialise the calls (the node spins on one
 * thread and holds a lock).
 */
class MotionPlanner {
 public:
  /** Throws std::runtime_error / std::invalid_argument on an unusable URDF or configuration. */
  MotionPlanner(const std::string& urdf, const PlannerConfig& config);
  ~MotionPlanner();

  IkResult computeIk(const std::string& arm, const Eigen::Isometry3d& pose,
                     const std::vector<double>& seed, double timeout, bool avoid_collisions,
                     const std::vector<double>& other);
  TrajectoryResult plan(const PlanRequest& req);
  TrajectoryResult planCartesian(const CartesianRequest& req);
  StateCheckResult checkState(const std::vector<double>& picker,
                              const std::vector<double>& catcher);
  /** Replaces the pieces and the held piece (nullptr: none); returns the new scene version. */
  int updateScene(const std::vector<PieceObject>& pieces, const HeldPiece* held);
  int sceneVersion() const { return scene_version_; }

  /**
   * Whether the straight joint line a -> b is collision-free, certified (conservative advancement):
   * at each sample a lower bound on the distance between the bodies limits the step to the next
   * one so that no contact can happen in between; a sample closer than the planning clearance
   * (padding level 1) to a still body, or twice that between moving bodies, fails the line.
   */
  bool segmentFree(const Vector14& a, const Vector14& b, int active, bool ignore_pieces,
                   double* last_valid = nullptr);
  /** Whether a state keeps the planning clearance (padding level 1). */
  bool stateValid(const Vector14& q, int active, bool ignore_pieces);

  const RobotModel& model() const { return *model_; }
  CollisionScene& scene() { return *scene_; }
  ArmKinematics& kinematics(int arm) { return *kin_[arm]; }
  const PlannerConfig& config() const { return config_; }
  size_t cacheSize() const { return cache_.size(); }

 private:
  struct Space;
  bool parseJoints(const std::vector<double>& v, int arm, const char* what, Vector7* q,
                   std::string* error) const;
  bool fullState(const std::string& arm, const std::vector<double>& start,
                 const std::vector<double>& other, int* active, Vector14* q,
                 std::string* error) const;
  std::string collisionText(const Vector14& q, int active, bool ignore_pieces);
  // The answer for a collision-free polyline `path`: its corners rounded by at most `deviation`
  // rad where the arcs keep the clearance (ignore_pieces as the polyline was checked), timed.
  TrajectoryResult finish(const std::vector<Vector14>& path, int active, double t0,
                          bool ignore_pieces, double deviation);
  // The leads of the staggered moves tried from start to goal (the first: the joints moving
  // towards home first, the others later), each once.
  std::vector<Eigen::VectorXd> homeFirst(const Vector14& start, const Vector14& goal,
                                         const Vector14& home, int active) const;
  // Whether the motion t of the active joints keeps the clearance (its chords within
  // kArcTolerance checked); if so, *out answers with it.
  bool curveFree(const TimedPath& t, int active, TrajectoryResult* out, double t0);
  // The first collision-free staggered move start -> goal of a few (joints moving towards `home`
  // first, all at once, all late, one arm first), in *out; false if none is free.
  bool staggeredMove(const Vector14& start, const Vector14& goal, const Vector14& home, int active,
                     double t0, TrajectoryResult* out);
  // The least time (s) any path start -> goal of the active joints can take: the slowest joint's
  // rest-to-rest time.
  double restToRestBound(const Vector14& start, const Vector14& goal, int active) const;
  // The fastest collision-free staggered way out and back start -> via -> goal (trajectory.h
  // staggeredVia()) of many: vias these shares (staggered_via_fractions) of the way towards `home`
  // from points along the straight line (kStaggeredViaFrom), moving all joints, one arm's or an
  // arm's shoulder and elbow, with every lead of homeFirst(); tried fastest first, at most
  // kMaxStaggeredWays of them. In *out; false if none is free.
  bool staggeredWay(const Vector14& start, const Vector14& goal, const Vector14& home, int active,
                    double t0, TrajectoryResult* out);
  // The cache of answers (keyed on the request and the scene version): a hit, stamped with this
  // query's planning time, or false; and storing an answer (the cache is emptied when full).
  bool cacheLookup(const std::string& key, double t0, TrajectoryResult* out) const;
  TrajectoryResult cacheStore(const std::string& key, const TrajectoryResult& r);

  PlannerConfig config_;
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<CollisionScene> scene_;
  std::array<std::unique_ptr<ArmKinematics>, 2> kin_;
  std::array<std::unique_ptr<Space>, 3> spaces_;  // by active - 1
  Vector14 base_q_;                               // the non-planned joints of the current query
  int scene_version_ = 0;
  std::unordered_map<std::string, TrajectoryResult> cache_;
};

}  // namespace dual_arm_htn

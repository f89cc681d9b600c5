// Collision checking of both arms, the static set-up and the puzzle pieces with FCL primitives.
#pragma once

#include <fcl/geometry/collision_geometry.h>
#include <fcl/narrowphase/collision_object.h>

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "dual_arm_htn/robot_model.h"

namespace dual_arm_htn {

/** A piece on the table, modelled as the cylinder enclosing its footprint. */
struct PieceObject {
  std::string id;
  double radius = 0.0;                                     // m
  double height = 0.0;                                     // m
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // base centre in the world, z = axis
};

/** The piece held by the picker, fixed to its tool frame. */
struct HeldPiece {
  std::string id;
  double radius = 0.0;
  double height = 0.0;
  Eigen::Isometry3d pose_in_tool = Eigen::Isometry3d::Identity();  // base centre in the tool frame
};

/** Which arms move in a query: pairs between bodies that both stay still are skipped. */
enum ActiveArms { kActivePicker = 1, kActiveCatcher = 2, kActiveBoth = 3 };

/**
 * Bodies of the scene with one FCL object per padding level (level 0 = exact geometry). Pairs that
 * are never checked (the allowed-collision matrix): bodies on one rigid link group, links adjacent
 * through one joint, static bodies among themselves, the held piece with the gripper that holds it,
 * and pairs of one arm found in collision in all or in none of 5000 random configurations
 * (overlapping by construction, or out of each other's reach). Not thread-safe.
 */
class CollisionScene {
 public:
  /**
   * `paddings[0]` must be 0; each further level inflates every primitive by that much (m).
   * `allowed_links`: further link pairs never checked (by name; throws on an unknown link).
   */
  CollisionScene(const RobotModel& model, const std::vector<double>& paddings,
                 const std::vector<std::pair<std::string, std::string>>& allowed_links = {},
                 const std::string& held_link = "picker_tool");

  int levels() const { return static_cast<int>(paddings_.size()); }
  /** Levels (from 0) whose checked pairs are those of level 1, so certified steps may use them. */
  int usableLevels() const { return usable_levels_; }
  double padding(int level) const { return paddings_[level]; }
  void setPieces(const std::vector<PieceObject>& pieces);
  /** nullptr: nothing held. */
  void setHeld(const HeldPiece* held);
  bool holding() const { return has_held_; }
  /**
   * Whether q collides at a padding level. `ignore_pieces` skips every pair with a piece (table
   * pieces and the held one), for moves that touch pieces on purpose. `contacts` (if given)
   * collects every colliding pair as "a b"; otherwise the check stops at the first contact.
   */
  bool inCollision(const Vector14& q, int level, int active = kActiveBoth,
                   bool ignore_pieces = false, std::vector<std::string>* contacts = nullptr);
  /**
   * The largest share of the joint step `dq` that can be taken from q with no contact: for each
   * checked pair, a lower bound on its exact distance (the gap of the axis-aligned boxes, or FCL's
   * distance when they overlap) divided by how fast the joints that move one body but not the
   * other can close it. Returns -1 on a contact or a pair closer than `keep` (m).
   */
  double safeStep(const Vector14& q, const Vector14& dq, int active, bool ignore_pieces,
                  double keep);
  /**
   * Per joint, a bound on the distance of any point moved by that joint from its axis (m), so a
   * joint-space step dq moves no point by more than sum_i reach_i |dq_i|.
   */
  const Vector14& reach() const { return reach_; }
  /** Allowed (never checked) pairs of robot links, as "a b". */
  std::vector<std::string> allowedPairs() const;
  /** Number of body pairs checked for a level and arm set (for diagnostics and tests). */
  size_t pairCount(int level, int active) const;
  const RobotModel& model() const { return model_; }

 private:
  struct Body {
    std::string name;
    int link = -1;  // robot link carrying the body; -1: fixed in the world (pieces)
    int group = 0;  // rigid group (links joined by fixed joints share one)
    int arm = -1;   // -1: never moves
    bool piece = false;
    uint32_t joints = 0;  // bit i: joint i moves the body
    double bound = 0.0;   // radius of a sphere around `local`'s origin enclosing the exact shape
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();  // in the link frame (or world)
    std::vector<std::unique_ptr<fcl::CollisionObjectd>> obj;  // per level
  };
  void addBody(const std::string& name, int link, const Geometry& g, bool piece);
  void rebuildPairs();
  void computeReach();
  bool allowed(const Body& a, const Body& b) const;

  const RobotModel& model_;
  std::vector<double> paddings_;
  int held_link_ = -1;
  std::vector<Body> bodies_;
  size_t n_robot_bodies_ = 0;  // robot bodies first, then pieces, then the held piece
  bool has_held_ = false;
  std::vector<int> group_of_link_;
  std::set<std::pair<int, int>> allowed_links_;
  std::vector<char> excluded_;  // [a * n + b]: same-arm pairs always or never colliding
  int usable_levels_ = 1;
  std::vector<std::vector<std::pair<int, int>>> pairs_;  // [level * 3 + active - 1]
  std::vector<Eigen::Isometry3d> frames_;
  Vector14 reach_ = Vector14::Zero();
};

}  // namespace dual_arm_htn

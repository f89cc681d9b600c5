// The two-arm set-up as a kinematic tree with collision primitives, read from the URDF.
// ROS-free: parses the URDF text with urdfdom.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace dual_arm_htn {

constexpr int kArmJoints = 7;
constexpr int kAllJoints = 2 * kArmJoints;
constexpr int kPicker = 0;
constexpr int kCatcher = 1;

using Vector7 = Eigen::Matrix<double, kArmJoints, 1>;
using Vector14 = Eigen::Matrix<double, kAllJoints, 1>;

/** The name of an arm ("picker" / "catcher"). */
const char* armName(int arm);
/** The arm index of a name, -1 if unknown. */
int armIndex(const std::string& name);

/** One collision primitive of a link, in the link frame. */
struct Geometry {
  enum Type { kBox, kCylinder, kSphere };
  Type type = kSphere;
  Eigen::Vector3d size =
      Eigen::Vector3d::Zero();  // box: x y z; cylinder: radius, length; sphere: r
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
};

/** One link of the tree; its frame follows from its parent's by origin * rotation(joint). */
struct Link {
  std::string name;
  int parent = -1;                                           // index of the parent link; -1: root
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // joint origin in the parent frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           // joint axis in the joint frame
  int joint = -1;  // index into the 14 arm joints (picker 0..6, catcher 7..13); -1: fixed
  int arm = -1;    // arm whose joints move this link; -1: fixed to the world
  std::vector<Geometry> geometry;
};

/**
 * The kinematic tree of the URDF with both arms' joints `{arm}_joint_1..7`.
 * Any other movable joint is an error (the set-up has none).
 */
class RobotModel {
 public:
  /** Parses the URDF text; throws std::runtime_error with the reason when it is unusable. */
  explicit RobotModel(const std::string& urdf_xml);

  const std::vector<Link>& links() const { return links_; }
  /** Index of a link by name, -1 if there is none. */
  int linkIndex(const std::string& name) const;
  /** World transforms of every link for the 14 joint values (picker first). */
  void forward(const Vector14& q, std::vector<Eigen::Isometry3d>* frames) const;
  const std::array<std::string, kAllJoints>& jointNames() const { return joint_names_; }
  const Vector14& lower() const { return lower_; }
  const Vector14& upper() const { return upper_; }
  const Vector14& velocityLimits() const { return velocity_; }
  const std::string& urdf() const { return urdf_; }
  /** True if link `ancestor` is `link` or one of its ancestors. */
  bool isAncestor(int ancestor, int link) const;

 private:
  std::string urdf_;
  std::vector<Link> links_;  // parents before children
  std::array<std::string, kAllJoints> joint_names_;
  Vector14 lower_, upper_, velocity_;
};

}  // namespace dual_arm_htn

#include "dual_arm_htn/robot_model.h"

#include <urdf_parser/urdf_parser.h>

#include <deque>
#include <map>
#include <stdexcept>

namespace dual_arm_htn {

const char* armName(int arm) { return arm == kPicker ? "picker" : "catcher"; }

int armIndex(const std::string& name) {
  if (name == "picker") return kPicker;
  if (name == "catcher") return kCatcher;
  return -1;
}

namespace {

Eigen::Isometry3d toEigen(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  t.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return t;
}

}  // namespace

RobotModel::RobotModel(const std::string& urdf_xml) : urdf_(urdf_xml) {
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) throw std::runtime_error("robot_description is not a valid URDF");
  for (int a = 0; a < 2; ++a)
    for (int j = 0; j < kArmJoints; ++j)
      joint_names_[a * kArmJoints + j] =
          std::string(armName(a)) + "_joint_" + std::to_string(j + 1);
  std::map<std::string, int> joint_index;
  for (int i = 0; i < kAllJoints; ++i) joint_index[joint_names_[i]] = i;

  std::vector<bool> seen(kAllJoints, false);
  std::deque<std::pair<urdf::LinkConstSharedPtr, int>> queue{{model->getRoot(), -1}};
  while (!queue.empty()) {
    auto [ul, parent] = queue.front();
    queue.pop_front();
    Link link;
    link.name = ul->name;
    link.parent = parent;
    if (parent >= 0) link.arm = links_[parent].arm;
    if (ul->parent_joint) {
      const urdf::Joint& uj = *ul->parent_joint;
      link.origin = toEigen(uj.parent_to_joint_origin_transform);
      if (uj.type != urdf::Joint::FIXED) {
        auto it = joint_index.find(uj.name);
        if (it == joint_index.end() || uj.type != urdf::Joint::REVOLUTE || !uj.limits)
          throw std::runtime_error("URDF joint '" + uj.name +
                                   "' is movable but not a limited revolute arm joint");
        link.joint = it->second;
        link.arm = it->second / kArmJoints;
        link.axis = Eigen::Vector3d(uj.axis.x, uj.axis.y, uj.axis.z).normalized();
        lower_[it->second] = uj.limits->lower;
        upper_[it->second] = uj.limits->upper;
        velocity_[it->second] = uj.limits->velocity;
        seen[it->second] = true;
      }
    }
    for (const auto& col : ul->collision_array) {
      if (!col || !col->geometry) continue;
      Geometry g;
      g.origin = toEigen(col->origin);
      switch (col->geometry->type) {
        case urdf::Geometry::BOX: {
          auto b = std::static_pointer_cast<urdf::Box>(col->geometry);
          g.type = Geometry::kBox;
          g.size = Eigen::Vector3d(b->dim.x, b->dim.y, b->dim.z);
          break;
        }
        case urdf::Geometry::CYLINDER: {
          auto c = std::static_pointer_cast<urdf::Cylinder>(col->geometry);
          g.type = Geometry::kCylinder;
          g.size = Eigen::Vector3d(c->radius, c->length, 0.0);
          break;
        }
        case urdf::Geometry::SPHERE: {
          auto s = std::static_pointer_cast<urdf::Sphere>(col->geometry);
          g.type = Geometry::kSphere;
          g.size = Eigen::Vector3d(s->radius, 0.0, 0.0);
          break;
        }
        default:
          throw std::runtime_error(
              "link '" + ul->name +
              "': only box, cylinder and sphere collision geometry is supported");
      }
      link.geometry.push_back(g);
    }
    links_.push_back(link);
    const int me = static_cast<int>(links_.size()) - 1;
    for (const auto& child : ul->child_links) queue.emplace_back(child, me);
  }
  for (int i = 0; i < kAllJoints; ++i)
    if (!seen[i]) throw std::runtime_error("URDF has no joint '" + joint_names_[i] + "'");
}

int RobotModel::linkIndex(const std::string& name) const {
  for (size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return static_cast<int>(i);
  return -1;
}

bool RobotModel::isAncestor(int ancestor, int link) const {
  for (int l = link; l >= 0; l = links_[l].parent)
    if (l == ancestor) return true;
  return false;
}

void RobotModel::forward(const Vector14& q, std::vector<Eigen::Isometry3d>* frames) const {
  frames->resize(links_.size());
  for (size_t i = 0; i < links_.size(); ++i) {
    const Link& l = links_[i];
    Eigen::Isometry3d t = l.parent >= 0 ? (*frames)[l.parent] * l.origin : l.origin;
    if (l.joint >= 0) t.rotate(Eigen::AngleAxisd(q[l.joint], l.axis));
    (*frames)[i] = t;
  }
}

}  // namespace dual_arm_htn

#include "dual_arm_htn/collision.h"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <random>
#include <stdexcept>

namespace dual_arm_htn {

namespace {

std::shared_ptr<fcl::CollisionGeometryd> makeShape(const Geometry& g, double pad) {
  switch (g.type) {
    case Geometry::kBox:
      return std::make_shared<fcl::Boxd>(g.size.x() + 2 * pad, g.size.y() + 2 * pad,
                                         g.size.z() + 2 * pad);
    case Geometry::kCylinder:
      return std::make_shared<fcl::Cylinderd>(g.size.x() + pad, g.size.y() + 2 * pad);
    case Geometry::kSphere:
    default:
      return std::make_shared<fcl::Sphered>(g.size.x() + pad);
  }
}

double boundingRadius(const Geometry& g) {
  switch (g.type) {
    case Geometry::kBox:
      return 0.5 * g.size.norm();
    case Geometry::kCylinder:
      return std::hypot(g.size.x(), 0.5 * g.size.y());
    case Geometry::kSphere:
    default:
      return g.size.x();
  }
}

Geometry pieceGeometry(double radius, double height) {
  Geometry g;
  g.type = Geometry::kCylinder;
  g.size = Eigen::Vector3d(radius, height, 0.0);
  g.origin.translation() = Eigen::Vector3d(0, 0, 0.5 * height);  // the pose is the base centre
  return g;
}

}  // namespace

CollisionScene::CollisionScene(
    const RobotModel& model, const std::vector<double>& paddings,
    const std::vector<std::pair<std::string, std::string>>& allowed_links,
    const std::string& held_link)
    : model_(model), paddings_(paddings) {
  for (const auto& [a, b] : allowed_links) {
    const int ia = model.linkIndex(a), ib = model.linkIndex(b);
    if (ia < 0 || ib < 0)
      throw std::runtime_error("allowed collision pair: no link '" + (ia < 0 ? a : b) +
                               "' in the URDF");
    allowed_links_.emplace(std::min(ia, ib), std::max(ia, ib));
  }
  if (paddings_.empty() || paddings_[0] != 0.0)
    throw std::runtime_error("collision padding levels must start with 0 (exact geometry)");
  for (size_t i = 1; i < paddings_.size(); ++i)
    if (!(paddings_[i] > paddings_[i - 1]))
      throw std::runtime_error("collision padding levels must increase");
  held_link_ = model.linkIndex(held_link);
  if (held_link_ < 0) throw std::runtime_error("held-piece link '" + held_link + "' not in URDF");
  const auto& links = model.links();
  group_of_link_.resize(links.size());
  for (size_t i = 0; i < links.size(); ++i) {
    const Link& l = links[i];
    // A link moved by no joint is its own group (so an arm's first link is adjacent to its base
    // only); a link fixed to a moving one rides in that one's group.
    group_of_link_[i] =
        (l.joint >= 0 || l.arm < 0) ? static_cast<int>(i) : group_of_link_[l.parent];
  }
  for (size_t i = 0; i < links.size(); ++i)
    for (const Geometry& g : links[i].geometry)
      addBody(links[i].name, static_cast<int>(i), g, false);
  n_robot_bodies_ = bodies_.size();
  model.forward(Vector14::Zero(), &frames_);
  for (Body& b : bodies_)
    if (b.arm < 0)
      for (auto& o : b.obj) {
        o->setTransform(frames_[b.link] * b.local);
        o->computeAABB();
      }

  // Pairs of one arm that collide in every random configuration overlap by construction (e.g. the
  // wrist sphere and the flange), and pairs that collide in none of them cannot reach each other
  // (as MoveIt's set-up assistant decides): both are left out of the checks.
  const size_t n = n_robot_bodies_;
  auto sample_hits = [&](size_t lev, int samples, std::vector<int>* hits) {
    std::mt19937 rng(7);
    hits->assign(n * n, 0);
    for (int s = 0; s < samples; ++s) {
      Vector14 q;
      for (int j = 0; j < kAllJoints; ++j)
        q[j] = std::uniform_real_distribution<double>(model.lower()[j], model.upper()[j])(rng);
      model.forward(q, &frames_);
      for (size_t a = 0; a < n; ++a) {
        Body& ba = bodies_[a];
        if (ba.arm < 0) continue;
        ba.obj[lev]->setTransform(frames_[ba.link] * ba.local);
        ba.obj[lev]->computeAABB();
      }
      for (size_t a = 0; a < n; ++a)
        for (size_t b = a + 1; b < n; ++b) {
          const Body &ba = bodies_[a], &bb = bodies_[b];
          if (ba.arm < 0 || ba.arm != bb.arm || allowed(ba, bb)) continue;
          if (!ba.obj[lev]->getAABB().overlap(bb.obj[lev]->getAABB())) continue;
          fcl::CollisionRequestd req;
          fcl::CollisionResultd res;
          fcl::collide(ba.obj[lev].get(), bb.obj[lev].get(), req, res);
          if (res.isCollision()) ++(*hits)[a * n + b];
        }
    }
  };
  const int kExactSamples = 5000, kPaddedSamples = 300;
  std::vector<int> hits;
  sample_hits(0, kExactSamples, &hits);
  excluded_.assign(n * n, 0);
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b) {
      const Body &ba = bodies_[a], &bb = bodies_[b];
      if (ba.arm < 0 || ba.arm != bb.arm || allowed(ba, bb)) continue;  // not sampled
      const int h = hits[a * n + b];
      excluded_[a * n + b] = h == 0 || h == kExactSamples;
    }
  // A padded level is usable for certified steps only if it needs no further exclusions: a pair
  // that always overlaps once padded would go unchecked at that level.
  usable_levels_ = 1;
  for (size_t lev = 1; lev < paddings_.size(); ++lev) {
    sample_hits(lev, kPaddedSamples, &hits);
    bool extra = false;
    for (size_t a = 0; a < n && !extra; ++a)
      for (size_t b = a + 1; b < n && !extra; ++b) {
        const Body &ba = bodies_[a], &bb = bodies_[b];
        if (ba.arm < 0 || ba.arm != bb.arm || allowed(ba, bb) || excluded_[a * n + b]) continue;
        extra = hits[a * n + b] == kPaddedSamples;
      }
    if (extra) break;
    usable_levels_ = static_cast<int>(lev) + 1;
  }
  for (Body& b : bodies_)
    if (b.arm < 0)
      for (auto& o : b.obj) {
        o->setTransform(frames_[b.link] * b.local);
        o->computeAABB();
      }
  rebuildPairs();
  computeReach();
}

void CollisionScene::addBody(const std::string& name, int link, const Geometry& g, bool piece) {
  Body b;
  b.name = name;
  b.link = link;
  b.piece = piece;
  b.local = g.origin;
  b.bound = boundingRadius(g);
  if (link >= 0) {
    b.group = group_of_link_[link];
    b.arm = model_.links()[link].arm;
    for (int l = link; l >= 0; l = model_.links()[l].parent)
      if (model_.links()[l].joint >= 0) b.joints |= 1u << model_.links()[l].joint;
  }
  for (double pad : paddings_)
    b.obj.push_back(std::make_unique<fcl::CollisionObjectd>(makeShape(g, pad)));
  bodies_.push_back(std::move(b));
}

bool CollisionScene::allowed(const Body& a, const Body& b) const {
  if (a.arm < 0 && b.arm < 0) return true;  // neither ever moves
  if (a.group == b.group) return true;      // one rigid body (the held piece and its gripper too)
  if (a.link >= 0 && b.link >= 0 &&
      allowed_links_.count({std::min(a.link, b.link), std::max(a.link, b.link)}))
    return true;
  const auto& links = model_.links();
  auto parent_group = [&](int g) {
    return links[g].parent >= 0 ? group_of_link_[links[g].parent] : -1;
  };
  if (parent_group(a.group) == b.group || parent_group(b.group) == a.group) return true;
  return false;
}

void CollisionScene::setPieces(const std::vector<PieceObject>& pieces) {
  std::unique_ptr<Body> held;
  if (has_held_) held = std::make_unique<Body>(std::move(bodies_.back()));
  bodies_.resize(n_robot_bodies_);
  for (const PieceObject& p : pieces) {
    if (!(p.radius > 0.0) || !(p.height > 0.0))
      throw std::invalid_argument("piece '" + p.id + "' needs a positive radius and height");
    const Geometry g = pieceGeometry(p.radius, p.height);
    addBody("piece_" + p.id, -1, g, true);
    Body& b = bodies_.back();
    for (auto& o : b.obj) {
      o->setTransform(p.pose * b.local);
      o->computeAABB();
    }
  }
  if (held) bodies_.push_back(std::move(*held));
  rebuildPairs();
}

void CollisionScene::setHeld(const HeldPiece* held) {
  if (has_held_) bodies_.pop_back();
  has_held_ = held != nullptr;
  if (held) {
    if (!(held->radius > 0.0) || !(held->height > 0.0))
      throw std::invalid_argument("held piece '" + held->id +
                                  "' needs a positive radius and height");
    Geometry g = pieceGeometry(held->radius, held->height);
    g.origin = held->pose_in_tool * g.origin;
    addBody("held_" + held->id, held_link_, g, true);
  }
  rebuildPairs();
  computeReach();
}

void CollisionScene::rebuildPairs() {
  const size_t n = bodies_.size(), nr = n_robot_bodies_;
  pairs_.assign(paddings_.size() * 3, {});
  for (size_t lev = 0; lev < paddings_.size(); ++lev)
    for (size_t a = 0; a < n; ++a)
      for (size_t b = a + 1; b < n; ++b) {
        const Body &ba = bodies_[a], &bb = bodies_[b];
        if (allowed(ba, bb)) continue;
        if (a < nr && b < nr && excluded_[a * nr + b]) continue;
        for (int active = 1; active <= 3; ++active) {
          const bool moves_a = ba.arm >= 0 && (active & (1 << ba.arm));
          const bool moves_b = bb.arm >= 0 && (active & (1 << bb.arm));
          if (moves_a || moves_b) pairs_[lev * 3 + active - 1].emplace_back(a, b);
        }
      }
}

void CollisionScene::computeReach() {
  // Distances between consecutive joint frames, and from a body's link frame to the body, do not
  // depend on q; chaining them bounds the distance of the body from each joint axis above it.
  const auto& links = model_.links();
  model_.forward(Vector14::Zero(), &frames_);
  reach_.setZero();
  for (const Body& b : bodies_) {
    if (b.arm < 0 || b.link < 0) continue;
    const Eigen::Vector3d centre = (frames_[b.link] * b.local).translation();
    double dist = (centre - frames_[group_of_link_[b.link]].translation()).norm() + b.bound;
    for (int g = group_of_link_[b.link]; g >= 0 && links[g].joint >= 0;) {
      reach_[links[g].joint] = std::max(reach_[links[g].joint], dist);
      const int up = links[g].parent >= 0 ? group_of_link_[links[g].parent] : -1;
      if (up < 0 || links[up].joint < 0) break;
      dist += (frames_[g].translation() - frames_[up].translation()).norm();
      g = up;
    }
  }
}

bool CollisionScene::inCollision(const Vector14& q, int level, int active, bool ignore_pieces,
                                 std::vector<std::string>* contacts) {
  model_.forward(q, &frames_);
  for (Body& b : bodies_) {
    if (b.arm < 0) continue;
    fcl::CollisionObjectd* o = b.obj[level].get();
    o->setTransform(frames_[b.link] * b.local);
    o->computeAABB();
  }
  bool hit = false;
  fcl::CollisionRequestd req;
  for (const auto& [a, b] : pairs_[level * 3 + active - 1]) {
    const Body &ba = bodies_[a], &bb = bodies_[b];
    if (ignore_pieces && (ba.piece || bb.piece)) continue;
    const fcl::CollisionObjectd *oa = ba.obj[level].get(), *ob = bb.obj[level].get();
    if (!oa->getAABB().overlap(ob->getAABB())) continue;
    fcl::CollisionResultd res;
    fcl::collide(oa, ob, req, res);
    if (!res.isCollision()) continue;
    hit = true;
    if (!contacts) return true;
    const std::string pair = ba.name + " " + bb.name;
    bool dup = false;
    for (const auto& c : *contacts) dup = dup || c == pair;
    if (!dup) contacts->push_back(pair);
  }
  return hit;
}

double CollisionScene::safeStep(const Vector14& q, const Vector14& dq, int active,
                                bool ignore_pieces, double keep) {
  model_.forward(q, &frames_);
  for (Body& b : bodies_) {
    if (b.arm < 0) continue;
    fcl::CollisionObjectd* o = b.obj[0].get();
    o->setTransform(frames_[b.link] * b.local);
    o->computeAABB();
  }
  // Per joint, how far its motion along dq can move any point it carries.
  double rate[kAllJoints];
  for (int i = 0; i < kAllJoints; ++i) rate[i] = reach_[i] * std::abs(dq[i]);
  double best = 1.0;
  fcl::DistanceRequestd req;
  for (const auto& [a, b] : pairs_[active - 1]) {  // level 0: exact shapes
    const Body &ba = bodies_[a], &bb = bodies_[b];
    if (ignore_pieces && (ba.piece || bb.piece)) continue;
    // Joints shared by both bodies move them together and do not change their distance.
    double r = 0.0;
    for (uint32_t m = ba.joints ^ bb.joints; m; m &= m - 1) r += rate[__builtin_ctz(m)];
    const fcl::CollisionObjectd *oa = ba.obj[0].get(), *ob = bb.obj[0].get();
    const fcl::AABBd &ea = oa->getAABB(), &eb = ob->getAABB();
    const double g = (ea.min_ - eb.max_).cwiseMax(eb.min_ - ea.max_).cwiseMax(0.0).norm();
    if (g >= keep && g >= best * r) continue;  // this pair allows the whole current step
    double d = g;
    if (g < keep) {
      fcl::DistanceResultd res;
      d = fcl::distance(oa, ob, req, res);
      if (d < keep) return -1.0;
    }
    if (r > 0.0) best = std::min(best, d / r);
  }
  return best;
}

std::vector<std::string> CollisionScene::allowedPairs() const {
  std::vector<std::string> out;
  const size_t nr = n_robot_bodies_;
  for (size_t a = 0; a < nr; ++a)
    for (size_t b = a + 1; b < nr; ++b) {
      const Body &ba = bodies_[a], &bb = bodies_[b];
      if (ba.name == bb.name) continue;
      if (allowed(ba, bb) || excluded_[a * nr + b]) {
        const std::string p = ba.name + " " + bb.name;
        bool dup = false;
        for (const auto& c : out) dup = dup || c == p;
        if (!dup) out.push_back(p);
      }
    }
  return out;
}

size_t CollisionScene::pairCount(int level, int active) const {
  return pairs_[level * 3 + active - 1].size();
}

}  // namespace dual_arm_htn

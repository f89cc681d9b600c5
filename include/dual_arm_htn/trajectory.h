// Time parameterisation of a joint-space polyline under per-joint velocity and acceleration limits.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace dual_arm_htn {

/** A timed joint trajectory: positions, velocities and accelerations at increasing times. */
struct TimedPath {
  std::vector<Eigen::VectorXd> q, qd, qdd;
  std::vector<double> t;  // s from the start
  double duration = 0.0;
};

/**
 * Parameterises the polyline through `waypoints` by its joint-space arc length s: the path is cut
 * into pieces of at most `step` (rad); on each piece the speed along s is limited by the joints'
 * velocity and acceleration limits scaled by the direction, at a corner by the acceleration needed
 * to turn within the neighbouring pieces, and it starts and ends at rest. A forward and a backward
 * pass give the fastest such speed profile (trapezoidal on a straight line, so both arms' joints
 * are synchronised and the slowest joint sets the time). Each piece is a constant acceleration of
 * s, and the speeds at corners are lowered until the cubic Hermite a controller follows through the
 * points (positions and velocities) stays within the limits everywhere. Deterministic for a given
 * path.
 */
TimedPath parameterize(const std::vector<Eigen::VectorXd>& waypoints, const Eigen::VectorXd& vmax,
                       const Eigen::VectorXd& amax, double step);

}  // namespace dual_arm_htn

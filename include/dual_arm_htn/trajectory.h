// Time parameterisation of a joint-space path under per-joint velocity and acceleration limits.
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

/** The waypoints without consecutive repeats (closer than 1e-12 rad): the corners of a path. */
std::vector<Eigen::VectorXd> dropRepeats(const std::vector<Eigen::VectorXd>& waypoints);

/**
 * A joint path through waypoints whose corners are rounded: at each interior waypoint a circular
 * arc in the plane of its two segments, tangent to both, replaces the corner, its middle at most
 * the corner's deviation (rad, joint-space norm) from the waypoint and its ends at most half way
 * along either segment. A corner of deviation 0 (or a reversal) stays sharp: the path stops there.
 * The path is C1 (its tangent continuous) wherever it does not stop, so it can be followed at
 * speed; every point of an arc lies within its corner's deviation of the polyline.
 */
class BlendedPath {
 public:
  /** A straight segment or a circular arc, by arc length from `s0`. */
  struct Piece {
    bool arc = false;
    double s0 = 0.0, len = 0.0;
    Eigen::VectorXd p0, dir;  // line: start and unit direction
    Eigen::VectorXd c, x, y;  // arc: centre, unit vectors to its start and along it there
    double r = 0.0;           // arc radius
    bool stop = false;        // the path rests at its start (a sharp corner)
  };

  /**
   * @param waypoints at least one point; consecutive repeats must be dropped first (dropRepeats).
   * @param deviation one value per interior waypoint (size waypoints - 2), each >= 0.
   * @throws std::invalid_argument on repeats, a wrong count or a negative deviation.
   */
  BlendedPath(const std::vector<Eigen::VectorXd>& waypoints, const std::vector<double>& deviation);

  double length() const { return length_; }
  const Eigen::VectorXd& start() const { return start_; }
  int dim() const { return dim_; }
  const std::vector<Piece>& pieces() const { return pieces_; }
  /** Whether interior waypoint `c` (0-based) is rounded by an arc. */
  bool blended(size_t c) const { return arc_of_[c] >= 0; }
  /** Whether the path comes to rest at interior waypoint `c` (a sharp corner). */
  bool stops(size_t c) const { return stop_[c]; }
  /**
   * Points along corner `c`'s arc, its ends included, such that the chords between them stay
   * within `tol` (rad) of the arc: a collision check of the chords (with a margin over `tol`)
   * checks the arc. Empty for a corner without an arc.
   */
  std::vector<Eigen::VectorXd> arcPoints(size_t c, double tol) const;

  /** Position, tangent (d/ds) and curvature vector (d2/ds2) of piece `k` at path length `s`. */
  void eval(size_t k, double s, Eigen::VectorXd* q, Eigen::VectorXd* dq,
            Eigen::VectorXd* ddq) const;

 private:
  std::vector<Piece> pieces_;
  std::vector<int> arc_of_;  // per interior waypoint: its arc's piece, or -1
  std::vector<bool> stop_;   // per interior waypoint: a sharp corner (the path stops)
  Eigen::VectorXd start_;
  double length_ = 0.0;
  int dim_ = 0;
};

/**
 * The (near) time-optimal timing of `path` from rest to rest with every joint's velocity and
 * acceleration within `vmax` and `amax`: the path speed is the fastest profile under the limits,
 * found by integrating the phase plane (path length s, speed squared) forwards at the largest
 * and backwards at the largest deceleration the limits allow, on a grid of step / 5 along s
 * (on a straight segment, where the limits are constant, exactly: a trapezoid whose switches fall
 * where they should; on an arc, where turning costs acceleration, at the grid's points). The
 * points (at most `step` rad apart, and wherever the path acceleration changes) are those a
 * controller follows as a cubic Hermite through positions and velocities; the whole timing is
 * stretched until that cubic is within the limits everywhere (on straight segments it is exact).
 * Deterministic for a given path.
 */
TimedPath parameterize(const BlendedPath& path, const Eigen::VectorXd& vmax,
                       const Eigen::VectorXd& amax, double step);

/**
 * parameterize() of the path through `waypoints` (repeats dropped) with every corner rounded by
 * at most `deviation` rad (0: sharp corners, at rest). On a straight line: the rest-to-rest
 * trapezoid of the slowest joint, every joint synchronised to it.
 */
TimedPath parameterize(const std::vector<Eigen::VectorXd>& waypoints, const Eigen::VectorXd& vmax,
                       const Eigen::VectorXd& amax, double step, double deviation);

/** The least time (s) in which one joint goes `distance` rad from rest to rest within `vmax` and
 * `amax`: a trapezoid, or a triangle when it cannot reach `vmax`. */
double restToRestTime(double distance, double vmax, double amax);

/**
 * A move from rest to rest in which every joint makes its own fastest move (restToRestTime), the
 * whole lasting as long as the slowest joint's: the least time any path from `start` to `goal`
 * can take. Joint j starts after `lead[j]` (in [0, 1]) of its slack, the time it could wait
 * (0: at once, 1: so as to arrive at the end), so the path is a curve, not the straight line, but
 * stays in the box between `start` and `goal`. Between two points every joint's acceleration is
 * constant (the points fall wherever one changes, and at most `step` rad of any joint apart), so
 * the cubic Hermite through the points is the motion itself, within the limits exactly.
 * @throws std::invalid_argument on mismatched sizes, a lead outside [0, 1] or a step <= 0.
 */
TimedPath staggered(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                    const Eigen::VectorXd& lead, const Eigen::VectorXd& vmax,
                    const Eigen::VectorXd& amax, double step);

/**
 * staggered() by way of `via`: a joint for which the via lies between its start and goal goes
 * straight (after `lead[j]` of its slack), one that turns back there makes two fastest moves, out
 * at once and back as late as it can. It lasts as long as the slowest joint's moves.
 * @throws std::invalid_argument as staggered().
 */
TimedPath staggeredVia(const Eigen::VectorXd& start, const Eigen::VectorXd& via,
                       const Eigen::VectorXd& goal, const Eigen::VectorXd& lead,
                       const Eigen::VectorXd& vmax, const Eigen::VectorXd& amax, double step);

/**
 * The duration (s) of staggeredVia(start, via, goal, ...) without making it: the slowest joint's
 * moves (two for a joint that turns back at `via`, one for the others), whatever the lead. Cheap:
 * the ways out and back can be ordered by it before any is made.
 * @throws std::invalid_argument on mismatched sizes.
 */
double staggeredViaTime(const Eigen::VectorXd& start, const Eigen::VectorXd& via,
                        const Eigen::VectorXd& goal, const Eigen::VectorXd& vmax,
                        const Eigen::VectorXd& amax);

/**
 * Points along a timed path whose joint accelerations are constant between its points (as
 * staggered() makes them), its points included, such that the chords between them stay within
 * `tol` (rad, joint-space norm) of the motion: a collision check of the chords checks the motion.
 */
std::vector<Eigen::VectorXd> chordPoints(const TimedPath& path, double tol);

}  // namespace dual_arm_htn

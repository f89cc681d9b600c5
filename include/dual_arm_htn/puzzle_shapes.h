// Footprints of the puzzle's shapes (the generators of config/puzzle.yaml), for collision models.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace dual_arm_htn {

/**
 * The footprint polygon of a shape spec, centred on its area centroid as config.py does:
 * kind "polygon" (params: x0 y0 x1 y1 ...), "regular" (n, circumradius, start_deg),
 * "star" (n, outer, inner), "ellipse" (a, b), "sector" (radius, angle_deg).
 * Throws std::invalid_argument on a bad spec.
 */
std::vector<Eigen::Vector2d> footprint(const std::string& kind, const std::vector<double>& params);

/** Radius of the smallest centroid-centred circle enclosing the footprint (m). */
double footprintRadius(const std::vector<Eigen::Vector2d>& polygon);

}  // namespace dual_arm_htn

// Angle unit conversion shared by the reports that print angles in degrees.
#pragma once

#include <cmath>

namespace smnet {

// Degrees per radian.
constexpr double kRadiansToDegrees = 180.0 / M_PI;

}  // namespace smnet

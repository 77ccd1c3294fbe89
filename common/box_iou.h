// Overlap of gravity-aligned 3D boxes: bird's-eye intersection area and 3D intersection over union.
#pragma once

#include "common/box3.h"

namespace smnet {

// Area in m^2 of the bird's-eye (x, y) intersection of the yaw-rotated rectangles of `a` and `b`,
// both in the same frame.
double BevIntersectionArea(const Box3& a, const Box3& b);

// Rotated 3D intersection over union in [0, 1] of `a` and `b`, both in the same frame; 0 when they
// do not overlap.
double BoxIoU3D(const Box3& a, const Box3& b);

// 3D intersection over union in [0, 1] that ignores yaw, treating each box as extending by its size
// along the frame's x, y and z axes.
double AxisAlignedIoU3D(const Box3& a, const Box3& b);

}  // namespace smnet

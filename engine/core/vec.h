// Vector aliases used throughout the engine (Eigen fixed-size types, no heap).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

namespace magbrush {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

}  // namespace magbrush

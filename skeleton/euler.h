// skeleton/euler.h — Euler angles in any axis order <-> quaternions (BVH's channel convention).
#pragma once

#include <span>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

namespace vid2rig {

// Rotation of channels applied in the listed order as intrinsic rotations (R = R_axis0 * R_axis1 * ...),
// which is how BVH composes its rotation channels. `axes` holds 'X', 'Y' or 'Z'; angles in degrees.
glm::quat QuatFromEulerDegrees(std::span<const char> axes, std::span<const double> degrees);

// The (z, x, y) angles in degrees with R = Rz(z) * Rx(x) * Ry(y), as BVH's "Zrotation Xrotation
// Yrotation" channels. When `previous` is given, returns the equivalent triple (including ±360°
// wraps and the mirrored solution) closest to it, so curves stay continuous between frames.
glm::dvec3 EulerZxyDegreesFromQuat(const glm::quat& rotation, const glm::dvec3* previous);

}  // namespace vid2rig

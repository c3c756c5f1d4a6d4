// skeleton/anthropometry.h — body proportions as fractions of standing height H.
//
// Source: D. A. Winter, "Biomechanics and Motor Control of Human Movement", segment-length figure after
// Drillis & Contini (1966); Yoo, Nixon & Harris (2002) place body points from the same kind of table.
// The paper we implement prints 0.1259 H for the shoulder half-width, a transposition of 0.1295 H
// (Winter's shoulder width 0.259 H); it also mixes "from the top" and "above the floor" conventions.
// Every height here is above the floor.
#pragma once

namespace vid2rig::anthropometry {

// Landmark heights above the floor, x H.
inline constexpr double kHeadTop = 1.000;
inline constexpr double kChin = 0.870;
inline constexpr double kShoulder = 0.818;  // acromion
inline constexpr double kChest = 0.720;     // nipple
inline constexpr double kElbow = 0.630;
inline constexpr double kHip = 0.530;       // greater trochanter
inline constexpr double kWrist = 0.485;
inline constexpr double kFingertip = 0.377;
inline constexpr double kKnee = 0.285;
inline constexpr double kAnkle = 0.039;

// Widths and segment lengths, x H.
inline constexpr double kShoulderWidth = 0.259;
inline constexpr double kShoulderHalfWidth = 0.129;  // body centre line to acromion
inline constexpr double kHipWidth = 0.191;
inline constexpr double kHeadHeight = 0.130;  // chin to top
inline constexpr double kUpperArm = 0.186;
inline constexpr double kForearm = 0.146;
inline constexpr double kHand = 0.108;
inline constexpr double kThigh = 0.245;
inline constexpr double kShank = 0.246;
inline constexpr double kFootLength = 0.152;
inline constexpr double kFootBreadth = 0.055;

// Points of the 16-joint model that the table does not name directly (our choice, documented in
// docs/formats.md): the abdomen sits at navel height, 0.600 H (Drillis & Contini), between the hip
// (0.530 H) and the chest (0.720 H); the neck joint sits midway between the shoulders and the chin;
// the head joint is the centre of the head, midway between the chin and the top.
inline constexpr double kAbdomen = 0.600;
inline constexpr double kNeck = (kShoulder + kChin) / 2;
inline constexpr double kHeadCentre = (kChin + kHeadTop) / 2;

}  // namespace vid2rig::anthropometry

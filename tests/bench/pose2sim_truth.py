#!/usr/bin/python3
"""Turn the Pose2Sim balancing trial's 3D markers into a vid2rig truth file for one camera.

pose2sim_truth.py TRC CALIB.toml CAM_NAME VIDEO_W VIDEO_H OUT.truth.json [front|back]

The .trc holds markers triangulated from the trial's four calibrated cameras (metres, Y up). Each of
our 14 tracked joints takes the marker of the same name (Head for the head); abdomen and chest, which
the markers lack, are derived as vid2rig does (navel and chest heights on the hip-centre/neck line).
"2d" is the projection into the camera, as shared/data/README.md says: calibration world (x, y, z) =
(Z, X, Y) of the .trc, then a pinhole with the camera's rvec/tvec, matrix and (k1, k2, p1, p2).
"3d" is in the frame vid2rig writes for this camera when front or back is given (the .trc's frame
otherwise): the camera's own axes, x image right, y image up, z toward the camera (front: the subject
faces the camera, so its left is on the image's right) or turned 180 deg about y (back). A monocular
converter cannot know the camera's roll and pitch, so this is what it can recover; hip-centred MPJPE
and the flat z = 0 baseline then measure depth along the camera's axis. The first frame's hip centre
is at x = z = 0 and its lower ankle at y = 0.
"""
import json
import math
import sys
import tomllib

import numpy as np

MARKERS = {"neck": "Neck", "head": "Head", "left_shoulder": "LShoulder", "left_elbow": "LElbow",
           "left_wrist": "LWrist", "right_shoulder": "RShoulder", "right_elbow": "RElbow",
           "right_wrist": "RWrist", "left_hip": "LHip", "left_knee": "LKnee", "left_ankle": "LAnkle",
           "right_hip": "RHip", "right_knee": "RKnee", "right_ankle": "RAnkle"}
JOINTS = ["abdomen", "chest", "neck", "head", "left_shoulder", "left_elbow", "left_wrist", "right_shoulder",
          "right_elbow", "right_wrist", "left_hip", "left_knee", "left_ankle", "right_hip", "right_knee",
          "right_ankle"]
# skeleton/anthropometry.h: hip 0.530, abdomen 0.600, chest 0.720, shoulder 0.818 (x height).
ABDOMEN_T = (0.600 - 0.530) / (0.818 - 0.530)
CHEST_T = (0.720 - 0.530) / (0.818 - 0.530)


def read_trc(path):
    lines = open(path).read().splitlines()
    names = [n for n in lines[3].split("\t")[2:] if n]
    rate = float(lines[2].split("\t")[0])
    frames = []
    for line in lines[5:]:
        values = line.split("\t")
        if len(values) < 2 + 3 * len(names) or not values[0].strip():
            continue
        xyz = np.array([float(v) for v in values[2:2 + 3 * len(names)]]).reshape(-1, 3)
        frames.append({n: xyz[i] for i, n in enumerate(names)})
    return rate, frames


def rodrigues(rvec):
    theta = np.linalg.norm(rvec)
    if theta < 1e-12:
        return np.eye(3)
    k = rvec / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K


def project(points_calib, cam):
    R = rodrigues(np.array(cam["rotation"]))
    t = np.array(cam["translation"])
    K = np.array(cam["matrix"])
    k1, k2, p1, p2 = cam["distortions"]
    pc = points_calib @ R.T + t
    x, y = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)


def world_from_trc(cam, facing):
    """(R, t): the converter's world for this camera from .trc coordinates, p_world = R p_trc + t."""
    calib_from_trc = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=float)  # calibration (x, y, z) = (Z, X, Y)
    world_from_camera = np.diag([1, -1, -1]) if facing == "front" else np.diag([-1, -1, 1])
    R = world_from_camera @ rodrigues(np.array(cam["rotation"])) @ calib_from_trc
    return R, world_from_camera @ np.array(cam["translation"])


def main():
    trc, calib, cam_name, width, height, out = sys.argv[1:7]
    facing = sys.argv[7] if len(sys.argv) > 7 else None
    if facing not in (None, "front", "back"):
        sys.exit("facing must be front or back")
    rate, frames = read_trc(trc)
    cam = tomllib.load(open(calib, "rb"))[cam_name]
    R, t = world_from_trc(cam, facing) if facing else (np.eye(3), np.zeros(3))
    if facing:  # first frame: hip centre at x = z = 0, lower ankle on y = 0
        first = {n: R @ v + t for n, v in frames[0].items()}
        hip = 0.5 * (first["LHip"] + first["RHip"])
        t = t - np.array([hip[0], min(first["LAnkle"][1], first["RAnkle"][1]), hip[2]])
    truth = {"fps": rate, "width": int(width), "height": int(height), "camera": "perspective",
             "subject_height_m": 1.72, "joints": JOINTS, "start_frames": 0, "lead_in_frames": 0, "frames": []}
    for markers in frames:
        p = {j: markers[m] for j, m in MARKERS.items()}
        hip = 0.5 * (p["left_hip"] + p["right_hip"])
        p["abdomen"] = hip + ABDOMEN_T * (p["neck"] - hip)
        p["chest"] = hip + CHEST_T * (p["neck"] - hip)
        xyz = np.array([p[j] for j in JOINTS])
        calib_xyz = xyz[:, [2, 0, 1]]  # calibration world = (Z, X, Y) of the .trc
        uv = project(calib_xyz, cam)
        world = xyz @ R.T + t
        truth["frames"].append({"2d": uv.round(3).tolist(), "3d": world.round(5).tolist()})
    json.dump(truth, open(out, "w"))


if __name__ == "__main__":
    main()

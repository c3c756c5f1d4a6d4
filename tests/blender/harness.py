"""What the check scripts share: arguments after '--', an empty scene, key ranges, the exit protocol.

Each check returns a list of failure lines; run() prints them, one per line, and exits 1 when there is
any (or on any exception: Blender itself would exit 0 after a Python error), else 0.
"""
import json
import sys
import traceback

import bpy
from mathutils import Vector


def script_args():
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def empty_scene():
    # The factory startup scene holds a cube, a camera and a light, which would count as objects.
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def armatures():
    return [o for o in bpy.data.objects if o.type == "ARMATURE"]


def key_frames(action, scale=1.0):
    """Sorted distinct keyed frames of an action (not action.frame_range: it pads single keys), with
    the distances from the first key times scale. Rounded so float32 times of one frame compare equal."""
    frames = [key.co.x for fcurve in action.fcurves for key in fcurve.keyframe_points]
    if not frames:
        return []
    first = min(frames)
    return sorted({round(first + (x - first) * scale, 3) for x in frames})


def active_action(obj):
    return obj.animation_data.action if obj.animation_data else None


def check_frame_span(action, n_frames, first_frames, scale=1.0):
    """Failure lines unless the action keys exactly n_frames frames, one apart, the first at one of
    first_frames; scale converts Blender frames to the clip's (non-integer frame rates)."""
    if action is None:
        return ["no action on the armature"]
    frames = key_frames(action, scale)
    if not frames:
        return [f"action {action.name} has no keys"]
    failures = []
    if frames[0] not in first_frames:
        failures.append(f"action {action.name} starts at frame {frames[0]}, expected one of {list(first_frames)}")
    span = frames[-1] - frames[0]
    if abs(span - (n_frames - 1)) > 1e-3:
        failures.append(f"action {action.name} spans {span:g} frames ({frames[0]:g}..{frames[-1]:g}), "
                        f"expected {n_frames - 1} for {n_frames} frames")
    if len(frames) != n_frames:
        failures.append(f"action {action.name} keys {len(frames)} distinct frames, expected {n_frames}")
    return failures


def read_joints_file(path):
    """(joint names, frames) of a vid2rig joints file."""
    with open(path) as f:
        joints_file = json.load(f)
    return joints_file["joints"], joints_file["frames"]


def sampled_frame(frame, n_frames):
    """The frame to compare: the given one, by default the middle."""
    frame = n_frames // 2 if frame is None else frame
    if not 0 <= frame < n_frames:
        raise UsageError(f"--frame {frame} outside 0..{n_frames - 1}")
    return frame


def normalized(name):
    # The joints file says left_hip where the BVH/glTF/FBX says LeftHip (output-contract.md).
    return name.replace("_", "").lower()


def blender_from_ours(xyz):
    # Ours: Y up, +Z toward the camera. Blender after a Y-up import (BVH -Z forward / Y up, FBX): Z up.
    x, y, z = xyz
    return Vector((x, -z, y))


def check_bone_heads(armature, names, joints_in_world_m, frame, tolerance_m):
    """Failure lines for joints without a bone, or whose bone head at the current scene frame is
    farther than tolerance_m from the joints file's position (our frame `frame`)."""
    bones_by_name = {normalized(b.name): b.name for b in armature.data.bones}
    missing = [n for n in names if normalized(n) not in bones_by_name]
    failures = [f"no bone for joints {', '.join(missing)}"] if missing else []
    for name, joint_in_world in zip(names, joints_in_world_m):
        if normalized(name) not in bones_by_name:
            continue
        pose_bone = armature.pose.bones[bones_by_name[normalized(name)]]
        head = armature.matrix_world @ pose_bone.head
        expected = blender_from_ours(joint_in_world)
        error_m = (head - expected).length
        if error_m > tolerance_m:
            failures.append(f"frame {frame}: bone {pose_bone.name} head at ({head.x:.4f}, {head.y:.4f}, "
                            f"{head.z:.4f}), joints file ({expected.x:.4f}, {expected.y:.4f}, "
                            f"{expected.z:.4f}) in Blender axes: off by {error_m * 1000:.2f} mm")
    return failures


def run(check, usage):
    try:
        failures = check(script_args())
    except UsageError as error:
        failures = [f"usage: {usage} ({error})"]
    except BaseException as error:  # SystemExit included
        failures = [f"ERROR: {type(error).__name__}: {error}".replace("\n", " ")]
        traceback.print_exc(file=sys.stderr)
    for line in failures:
        print(line)
    sys.stdout.flush()
    sys.exit(1 if failures else 0)


class UsageError(Exception):
    pass

"""Blender's BVH importer reads our BVH as the joints file says: one armature, a bone per joint, every
frame keyed, and at a sampled frame every bone head where the joints file puts that joint.

    blender --background --factory-startup --python check_bvh.py -- FILE.bvh JOINTS.json [--frame N]
        [--tolerance METRES]
"""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402
import shims  # noqa: E402

USAGE = "check_bvh.py FILE.bvh JOINTS.json [--frame N] [--tolerance METRES]"
FIRST_FRAME = 1  # import_anim.bvh(frame_start=1): our frame f is Blender frame f + 1


def parse_args(args):
    positional, frame, tolerance_m = [], None, 1e-3
    it = iter(args)
    for arg in it:
        if arg == "--frame":
            frame = int(next(it))
        elif arg == "--tolerance":
            tolerance_m = float(next(it))
        else:
            positional.append(arg)
    if len(positional) != 2:
        raise harness.UsageError("need FILE.bvh and JOINTS.json")
    return positional[0], positional[1], frame, tolerance_m


def import_bvh(path):
    harness.empty_scene()
    with shims.open_without_universal_mode():
        result = bpy.ops.import_anim.bvh(
            filepath=path, axis_forward="-Z", axis_up="Y", global_scale=1.0, rotate_mode="NATIVE",
            frame_start=FIRST_FRAME, use_fps_scale=False, update_scene_duration=True)
    if "FINISHED" not in result:
        raise RuntimeError(f"BVH import of {path} failed")


def check(args):
    bvh_path, joints_path, frame, tolerance_m = parse_args(args)
    names, frames = harness.read_joints_file(joints_path)
    n_frames = len(frames)
    frame = harness.sampled_frame(frame, n_frames)

    import_bvh(bvh_path)
    armatures = harness.armatures()
    if len(armatures) != 1:
        return [f"{len(armatures)} armatures, expected 1"]
    armature = armatures[0]
    failures = []
    if len(armature.data.bones) != len(names):
        failures.append(f"{len(armature.data.bones)} bones, expected {len(names)} (one per joint)")
    failures += harness.check_frame_span(harness.active_action(armature), n_frames, [FIRST_FRAME])
    scene = bpy.context.scene
    if scene.frame_start > FIRST_FRAME or scene.frame_end < FIRST_FRAME + n_frames - 1:
        failures.append(f"scene frames {scene.frame_start}..{scene.frame_end} do not cover "
                        f"{FIRST_FRAME}..{FIRST_FRAME + n_frames - 1}")
    scene.frame_set(FIRST_FRAME + frame)
    return failures + harness.check_bone_heads(armature, names, frames[frame]["world"], frame, tolerance_m)


harness.run(check, USAGE)

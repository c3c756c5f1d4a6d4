"""Blender's FBX importer reads our FBX as one armature with N_JOINTS bones and an action keying every
frame; with --joints, every bone head at a sampled frame (default the middle) also sits where the
joints file puts that joint (so the FBX is in metres, Y up, not rotated); with --no-mesh, no mesh.

    blender --background --factory-startup --python check_fbx.py -- FILE.fbx N_FRAMES N_JOINTS
        [--joints JOINTS.json [--frame N] [--tolerance METRES]] [--no-mesh]
"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import harness  # noqa: E402

USAGE = "check_fbx.py FILE.fbx N_FRAMES N_JOINTS [--joints JOINTS.json [--frame N] [--tolerance METRES]] [--no-mesh]"
# The FBX importer puts time 0 at the scene's start frame (1 in a fresh scene); accept 0 for other versions.
FIRST_FRAMES = (0, 1)


def parse_args(args):
    positional, joints_path, frame, tolerance_m, mesh = [], None, None, 1e-3, True
    it = iter(args)
    for arg in it:
        if arg == "--no-mesh":
            mesh = False
        elif arg == "--joints":
            joints_path = next(it)
        elif arg == "--frame":
            frame = int(next(it))
        elif arg == "--tolerance":
            tolerance_m = float(next(it))
        else:
            positional.append(arg)
    if len(positional) != 3:
        raise harness.UsageError("need FILE.fbx, N_FRAMES and N_JOINTS")
    return positional[0], int(positional[1]), int(positional[2]), joints_path, frame, tolerance_m, mesh


def set_clip_frame(first_key, frame, frames_per_clip_frame):
    """Moves the scene to our frame `frame` (Blender keys it at first_key + frame * frames_per_clip_frame)."""
    subframe, whole = math.modf(first_key + frame * frames_per_clip_frame)
    bpy.context.scene.frame_set(int(whole), subframe=subframe)


def check(args):
    path, n_frames, n_joints, joints_path, frame, tolerance_m, mesh = parse_args(args)
    if not os.path.isfile(path):
        return [f"{path}: no such file"]
    harness.empty_scene()
    result = bpy.ops.import_scene.fbx(filepath=path, use_anim=True, ignore_leaf_bones=False)
    if "FINISHED" not in result:
        return [f"FBX import of {path} failed"]
    armatures = harness.armatures()
    if len(armatures) != 1:
        return [f"{len(armatures)} armatures, expected 1"]
    armature = armatures[0]
    failures = []
    if not mesh:
        meshes = [o.name for o in bpy.data.objects if o.type == "MESH"]
        if meshes:
            failures.append(f"meshes {', '.join(meshes)}, expected none")
    if len(armature.data.bones) != n_joints:
        failures.append(f"{len(armature.data.bones)} bones, expected {n_joints}")
    # The importer sets render.fps to round(file rate) and fps_base so that fps / fps_base is the file's
    # rate, but keys at time * render.fps: frames of the clip are fps_base Blender frames apart.
    fps_base = bpy.context.scene.render.fps_base
    action = harness.active_action(armature)
    failures += harness.check_frame_span(action, n_frames, FIRST_FRAMES, 1.0 / fps_base)
    if joints_path and action is not None and not failures:
        names, frames = harness.read_joints_file(joints_path)
        frame = harness.sampled_frame(frame, len(frames))
        set_clip_frame(harness.key_frames(action)[0], frame, fps_base)
        failures += harness.check_bone_heads(armature, names, frames[frame]["world"], frame, tolerance_m)
    return failures


harness.run(check, USAGE)

"""Blender's glTF importer reads our GLB/glTF as one armature with the expected bones, an action that
keys every frame, and a mesh skinned to the armature (with --no-mesh: no mesh at all, and still the
armature, which the importer builds from the skin).

    blender --background --factory-startup --python check_glb.py -- FILE.glb N_FRAMES [N_JOINTS] [--fps F]
        [--no-mesh]

The scene's frame rate is set to the file's before the import (exporters/blender/glb_to_fbx.py does the
same), as the importer keys frame = time * scene fps.
"""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "exporters", "blender"))
import glb_to_fbx  # noqa: E402
import harness  # noqa: E402
import shims  # noqa: E402

USAGE = "check_glb.py FILE.glb N_FRAMES [N_JOINTS] [--fps F] [--no-mesh]"
# Blender's glTF importer puts time 0 at frame 0 (3.4) or at the scene start (newer versions).
FIRST_FRAMES = (0, 1)


def parse_args(args):
    positional, fps, mesh = [], None, True
    it = iter(args)
    for arg in it:
        if arg == "--fps":
            fps = float(next(it))
        elif arg == "--no-mesh":
            mesh = False
        else:
            positional.append(arg)
    if len(positional) not in (2, 3):
        raise harness.UsageError("need FILE and N_FRAMES")
    n_joints = int(positional[2]) if len(positional) == 3 else None
    return positional[0], int(positional[1]), n_joints, fps, mesh


def is_skinned_to(mesh, armature):
    by_modifier = any(m.type == "ARMATURE" and m.object == armature for m in mesh.modifiers)
    by_parent = mesh.parent == armature and mesh.parent_type == "ARMATURE"
    return by_modifier or by_parent


def check(args):
    path, n_frames, n_joints, fps, mesh = parse_args(args)
    failures = []
    if fps is not None:
        file_fps = glb_to_fbx.clip_fps(glb_to_fbx.read_gltf_json(path))
        if file_fps is None or abs(file_fps - fps) > 1e-3 * fps:
            failures.append(f"keyframe times give {file_fps} fps, expected {fps:g}")
    shims.fix_numpy_bool()
    glb_to_fbx.import_glb(path)  # empty scene, scene fps = the file's, import
    armatures = harness.armatures()
    if len(armatures) != 1:
        return failures + [f"{len(armatures)} armatures, expected 1"]
    armature = armatures[0]
    if n_joints is not None and len(armature.data.bones) != n_joints:
        failures.append(f"{len(armature.data.bones)} bones, expected {n_joints}")
    failures += harness.check_frame_span(harness.active_action(armature), n_frames, FIRST_FRAMES)
    if not mesh:
        meshes = [o.name for o in bpy.data.objects if o.type == "MESH"]
        return failures + ([f"meshes {', '.join(meshes)}, expected none"] if meshes else [])
    skinned = [o for o in bpy.data.objects if o.type == "MESH" and is_skinned_to(o, armature)]
    if not skinned:
        failures.append("no mesh skinned to the armature")
    bone_names = {b.name for b in armature.data.bones}
    for mesh in skinned:
        if not any(g.name in bone_names for g in mesh.vertex_groups):
            failures.append(f"mesh {mesh.name} has no vertex group named after a bone")
    return failures


harness.run(check, USAGE)

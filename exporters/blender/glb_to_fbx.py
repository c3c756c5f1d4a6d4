"""Converts a skinned, animated GLB to FBX with Blender's own exporters (vid2rig's FBX writer runs this).

    blender --background --factory-startup --python glb_to_fbx.py -- IN.glb OUT.fbx

Blender's FBX exporter is used because Debian's Assimp 5.2.5 writes FBX files with animated skeletons
that neither Blender nor Assimp can read back. Exits 1 with one line on stderr on any failure: Blender
itself exits 0 after an uncaught Python error, so everything runs inside one try/except.
"""
import json
import os
import struct
import sys
import warnings

import bpy


def apply_numpy_bool_shim():
    # Blender 3.4's glTF importer uses numpy.bool, which numpy 1.24 (Debian 12) removed; the alias
    # is only added where it is missing so newer Blender/numpy pairs are left alone.
    import numpy
    with warnings.catch_warnings():  # numpy 1.24 warns on the very lookup of the removed name
        warnings.simplefilter("ignore")
        if not hasattr(numpy, "bool"):
            numpy.bool = bool


def script_args():
    argv = sys.argv
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    if len(args) != 2:
        raise ValueError("usage: blender --background --factory-startup --python glb_to_fbx.py -- IN.glb OUT.fbx")
    return args


def read_gltf_json(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] != b"glTF":
        return json.loads(data)
    # GLB: 12-byte header, then the JSON chunk (length, type, bytes).
    json_length, = struct.unpack_from("<I", data, 12)
    return json.loads(data[20:20 + json_length])


def clip_fps(gltf):
    """Frame rate of the file's first animation: vid2rig writes keyframe times frame / fps."""
    animations = gltf.get("animations") or []
    if not animations:
        return None
    accessors = gltf["accessors"]
    inputs = [accessors[s["input"]] for s in animations[0]["samplers"]]
    longest = max(inputs, key=lambda a: a["count"])
    duration_s = longest["max"][0] - longest["min"][0]
    if longest["count"] < 2 or duration_s <= 0:
        return None
    return (longest["count"] - 1) / duration_s


def set_scene_fps(fps):
    # The glTF importer keys frame = time * render.fps (an integer) and the FBX exporter writes
    # time = frame * fps_base / fps; the scene rate must be the clip's or frames are merged or invented.
    render = bpy.context.scene.render
    render.fps = max(1, round(fps))
    render.fps_base = render.fps / fps
    return render.fps / fps


def retime_actions(scale):
    # Non-integer rates (29.97): move the keys from time * round(fps) to time * fps, whole frames.
    for action in bpy.data.actions:
        for fcurve in action.fcurves:
            for key in fcurve.keyframe_points:
                key.co.x /= scale
                key.handle_left.x /= scale
                key.handle_right.x /= scale


def import_glb(path):
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such file")
    apply_numpy_bool_shim()
    # The factory startup scene holds a cube, a camera and a light: start from an empty one.
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    gltf = read_gltf_json(path)
    fps = clip_fps(gltf)
    scale = set_scene_fps(fps) if fps else 1.0
    result = bpy.ops.import_scene.gltf(filepath=path)
    if "FINISHED" not in result:
        raise RuntimeError(f"glTF import of {path} failed")
    if abs(scale - 1.0) > 1e-9:
        retime_actions(scale)
    armatures = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    if not armatures:
        raise RuntimeError(f"{path} has no skeleton")
    end_sites_to_bone_frames(gltf, armatures)
    return armatures


END_SITE = "vid2rig_end_site"


def node_world_matrices(gltf):
    """Each glTF node's rest world matrix (its static TRS or matrix, up the parents)."""
    from mathutils import Matrix, Quaternion, Vector
    nodes = gltf.get("nodes") or []
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}

    def local(node):
        if "matrix" in node:
            m = node["matrix"]
            return Matrix([m[0:4], m[4:8], m[8:12], m[12:16]]).transposed()  # glTF is column-major
        t = Vector(node.get("translation", (0, 0, 0)))
        x, y, z, w = node.get("rotation", (0, 0, 0, 1))
        s = node.get("scale", (1, 1, 1))
        return Matrix.Translation(t) @ Quaternion((w, x, y, z)).to_matrix().to_4x4() @ Matrix.Diagonal((*s, 1))

    worlds = []
    for i in range(len(nodes)):
        m, n = local(nodes[i]), i
        while n in parent:
            n = parent[n]
            m = local(nodes[n]) @ m
        worlds.append(m)
    return worlds


def end_sites_to_bone_frames(gltf, armatures):
    """vid2rig's End Site extra is in the glTF node's frame, which the importer keeps as a bone property
    (on the bone and its pose bone). Its bone heuristic may turn a bone away from that frame, and the FBX
    is written in the bone's frame, with the pose bone's properties: re-express each End Site there
    (through the rest world), so that vid2rig reads it back in place."""
    from mathutils import Matrix, Vector
    nodes = gltf.get("nodes") or []
    index = {}  # the skin's joints by name, first wins (not the mesh node "Body")
    for skin in gltf.get("skins") or []:
        for joint in skin.get("joints", []):
            index.setdefault(nodes[joint].get("name"), joint)
    worlds = node_world_matrices(gltf)
    bpy.context.view_layer.update()  # matrix_world as imported
    y_up_to_z_up = Matrix(((1, 0, 0, 0), (0, 0, -1, 0), (0, 1, 0, 0), (0, 0, 0, 1)))  # the importer's axes
    for armature in armatures:
        for bone in armature.data.bones:
            if END_SITE not in bone:
                continue
            pose_bone = armature.pose.bones[bone.name]
            if bone.name not in index:  # renamed by Blender (63 bytes, ".001"): not ours to place, so dropped
                del bone[END_SITE]
                if END_SITE in pose_bone:
                    del pose_bone[END_SITE]
                continue
            tip_in_node = Vector(tuple(bone[END_SITE]) + (1.0,))
            tip_in_world = y_up_to_z_up @ worlds[index[bone.name]] @ tip_in_node
            bone_in_world = armature.matrix_world @ bone.matrix_local
            tip_in_bone = list((bone_in_world.inverted() @ tip_in_world).xyz)
            bone[END_SITE] = tip_in_bone
            pose_bone[END_SITE] = tip_in_bone  # what the FBX exporter writes


def key_range(action):
    # Not action.frame_range: that widens a single-key action to two frames.
    frames = [key.co.x for fcurve in action.fcurves for key in fcurve.keyframe_points]
    return (min(frames), max(frames)) if frames else None


def fit_frame_range_to_actions(armatures):
    # The exporter bakes the scene's frame range: make it the action's, so no frame is lost or added.
    ranges = [key_range(o.animation_data.action) for o in armatures
              if o.animation_data and o.animation_data.action]
    ranges = [r for r in ranges if r]
    if not ranges:
        raise RuntimeError("the armature has no animation")
    scene = bpy.context.scene
    scene.frame_start = int(round(min(r[0] for r in ranges)))
    scene.frame_end = int(round(max(r[1] for r in ranges)))


def export_fbx(path):
    result = bpy.ops.export_scene.fbx(
        filepath=path,
        object_types={"ARMATURE", "MESH"},
        use_selection=False,
        apply_unit_scale=True,
        apply_scale_options="FBX_SCALE_NONE",
        # Blender's scene is Z up after the glTF import; these axes write FBX's usual Y up, -Z forward.
        axis_forward="-Z",
        axis_up="Y",
        use_mesh_modifiers=False,
        add_leaf_bones=False,
        # The glTF importer keeps our nodes' extras as bone properties: vid2rig_end_site, the End Site that
        # neither glTF nor FBX has a field for, travels on to the FBX this way (Assimp reads it back).
        use_custom_props=True,
        primary_bone_axis="Y",
        secondary_bone_axis="X",
        bake_anim=True,
        bake_anim_use_all_bones=True,
        bake_anim_use_nla_strips=False,
        bake_anim_use_all_actions=False,
        bake_anim_force_startend_keying=True,
        bake_anim_step=1.0,
        bake_anim_simplify_factor=0.0,
        path_mode="AUTO",
        embed_textures=False)
    if "FINISHED" not in result:
        raise RuntimeError(f"FBX export to {path} failed")


def main():
    in_path, out_path = script_args()
    armatures = import_glb(in_path)
    fit_frame_range_to_actions(armatures)
    export_fbx(out_path)


if __name__ == "__main__":
    try:
        main()
    except BaseException as error:  # SystemExit included: Blender must not exit 0 on any failure.
        print(f"glb_to_fbx: {error}".replace("\n", " "), file=sys.stderr)
        sys.stderr.flush()
        sys.exit(1)

#!/usr/bin/env python3
"""Integration tests: vid2rig's files read by the real external clients (Khronos glTF-Validator,
Blender, the assimp CLI), and vid2rig's own command line. Standard library only.

    integration.py --vid2rig BIN --source-dir DIR --shared-dir DIR --work-dir DIR TEST

Exit 0 pass, 1 fail (one line per failure), 77 skipped (ctest SKIP_RETURN_CODE) when ../shared is absent.
"""
import argparse
import glob
import json
import math
import os
import pty
import re
import select
import shutil
import signal
import subprocess
import sys
import time

SKIP = 77
INSTALL_HINT = "run scripts/install-deps.sh --test"
FORMATS = ("bvh", "glb", "gltf", "fbx", "json")
# The shared mocap clips whose GLB must pass the Khronos validator: CMU and the Xia style set.

class Failed(Exception):
    pass


class Context:
    def __init__(self, args):
        self.vid2rig = os.path.abspath(args.vid2rig)
        self.source_dir = os.path.abspath(args.source_dir)
        self.shared_dir = os.path.abspath(args.shared_dir)
        self.work_dir = os.path.abspath(args.work_dir)
        self.failures = []

    # --- inputs ---------------------------------------------------------------------------------
    def has_shared(self):
        return os.path.isdir(os.path.join(self.shared_dir, "data"))

    def need_shared(self):
        """Skips the test here when ../shared is absent, unless what ran before already failed."""
        if not self.has_shared() and not self.failures:
            print(f"SKIPPED: ../shared absent ({self.shared_dir})")
            sys.exit(SKIP)
        if not self.has_shared():
            raise Failed(f"../shared absent ({self.shared_dir}): the rest of the test did not run")

    def mocap(self, name):
        return os.path.join(self.shared_dir, "data", "mocap", name)

    def body_model_bvh(self):
        """A body-model clip made by vid2rig itself: the bundled CMU walk mapped onto the 16-joint model."""
        os.makedirs(self.out("input"), exist_ok=True)  # not beside the outputs of the same stem
        path = self.out(os.path.join("input", "body_model_walk.bvh"))
        if not os.path.isfile(path):
            self.run([self.vid2rig, "convert", os.path.join(self.source_dir, "samples", "cmu_05_01.bvh"),
                      "--body-model", "-o", path])
        return path

    # --- tools ----------------------------------------------------------------------------------
    def tool(self, name, env_var=None):
        path = os.environ.get(env_var) if env_var else None
        path = path or shutil.which(name)
        if not path:
            raise Failed(f"{name} not found on PATH: {INSTALL_HINT}")
        return path

    def blender_check(self, script, *args, timeout=300):
        blender = self.tool("blender", "VID2RIG_BLENDER")
        script_path = os.path.join(self.source_dir, "tests", "blender", script)
        # --python-exit-code: a script that does not even compile must not let Blender exit 0.
        result = self.run([blender, "--background", "--factory-startup", "--python-exit-code", "1",
                           "--python", script_path, "--",
                           *args], timeout=timeout, check=False)
        if result.returncode != 0:
            # The check prints its failure lines on stdout among Blender's own noise; keep them.
            lines = [l for l in result.stdout.splitlines() if not l.startswith(("\t", " ", "Blender "))]
            self.fail(f"{script} {' '.join(os.path.basename(a) for a in args)}: exit {result.returncode}",
                      lines[-20:] + result.stderr.splitlines()[-5:])

    def assimp_info(self, path):
        assimp = self.tool("assimp")
        result = self.run([assimp, "info", path], timeout=120)
        return AssimpInfo(result.stdout)

    # --- running --------------------------------------------------------------------------------
    def run(self, cmd, timeout=300, check=True, env=None):
        try:
            result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                    env=child_environment(env), errors="replace")
        except subprocess.TimeoutExpired:
            raise Failed(f"timed out after {timeout} s: {' '.join(cmd)}")
        if check and result.returncode != 0:
            raise Failed(f"exit {result.returncode}: {' '.join(cmd)}\n" +
                         "\n".join((result.stdout + result.stderr).splitlines()[-20:]))
        return result

    def convert(self, input_path, *outputs, joints=None, options=()):
        cmd = [self.vid2rig, "convert", input_path, *options]
        for out in outputs:
            cmd += ["-o", out]
        if joints:
            cmd += ["--joints", joints]
        self.run(cmd)

    def out(self, name):
        return os.path.join(self.work_dir, name)

    def fail(self, message, details=()):
        self.failures.append(message)
        print(f"FAIL: {message}")
        for line in details:
            print(f"    {line}")


def child_environment(env=None):
    """env (default ours) without the interpreter directories a pyenv shim or a venv put first on PATH:
    Debian's Blender takes its Python home from the first python3 on PATH, and under pyenv's 3.11 it
    then misses Debian's dist-packages (numpy), so every glTF import fails."""
    env = dict(os.environ if env is None else env)
    shadowing = [os.path.join(env["PYENV_ROOT"], "versions")] if env.get("PYENV_ROOT") else []
    shadowing += [env["VIRTUAL_ENV"]] if env.get("VIRTUAL_ENV") else []
    entries = env.get("PATH", "").split(os.pathsep)
    env["PATH"] = os.pathsep.join(e for e in entries
                                  if not any(e == d or e.startswith(d + os.sep) for d in shadowing))
    return env


def normalized(name):
    """Joint names compare as the contract maps them: joints file left_hip, BVH/glTF node LeftHip."""
    return name.replace("_", "").lower()


def missing_joints(joint_names, node_names):
    nodes = {normalized(n) for n in node_names}
    return [n for n in joint_names if normalized(n) not in nodes]


class AssimpInfo:
    """The parts of `assimp info` output the tests read: the summary counts and the node names."""

    def __init__(self, text):
        self.text = text
        self.counts = {m.group(1): int(m.group(2))
                       for m in re.finditer(r"^(Nodes|Meshes|Animations|Bones|Animation Channels):\s+(\d+)",
                                            text, re.M)}
        self.nodes = []
        if "Node hierarchy:" in text:
            for line in text.split("Node hierarchy:", 1)[1].splitlines():
                name = re.sub(r"^[\s│├└╴─]+", "", line)
                name = re.sub(r" \(mesh[^)]*\)$", "", name).strip()
                if name:
                    self.nodes.append(name)


# --- BVH facts the tests compare against ------------------------------------------------------
def bvh_facts(path):
    """(joint names in file order, frame count, fps) from a BVH's text."""
    names, frames, frame_time = [], None, None
    with open(path) as f:
        for line in f:
            tokens = line.split()
            if tokens[:1] in (["ROOT"], ["JOINT"]):
                names.append(tokens[1])
            elif tokens[:1] == ["Frames:"]:
                frames = int(tokens[1])
            elif tokens[:2] == ["Frame", "Time:"]:
                frame_time = float(tokens[2])
                break
    if frames is None or not frame_time:
        raise Failed(f"{path}: no Frames / Frame Time")
    return names, frames, 1.0 / frame_time


def end_sites(path):
    """The End Site offsets of a BVH, in file order."""
    sites, lines = [], open(path).read().split("MOTION")[0].splitlines()
    for i, line in enumerate(lines):
        if line.strip() == "End Site":
            sites.append([float(v) for v in lines[i + 2].split()[1:4]])
    return sites


# A rig whose root branches three ways (legs apart, spine up) with a leaf on each branch: Blender's glTF
# importer turns such a root's bone (and so its leaves) away from the glTF node frames, which the End Sites
# that glb_to_fbx.py carries into the FBX have to survive.
BRANCHING_BVH = """HIERARCHY
ROOT Hips
{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT LeftLeg
	{
		OFFSET 0.2 -0.1 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0 -0.4 0.05
		}
	}
	JOINT RightLeg
	{
		OFFSET -0.2 -0.1 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0.03 -0.4 0
		}
	}
	JOINT Spine
	{
		OFFSET 0 0.3 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0.1 0.2 -0.1
		}
	}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 1 0 0 0 0 0 0 0 0 0 0 0 0 0
0 1 0 10 0 0 5 0 0 0 5 0 0 0 10
0 1 0 20 0 0 10 0 0 0 10 0 0 0 20
"""


def joints_file_facts(path):
    with open(path) as f:
        joints = json.load(f)
    return joints["joints"], len(joints["frames"])


# --- the tests --------------------------------------------------------------------------------
def khronos_validator_foreign_files(ctx):
    """Every shared mocap clip (CMU, Bandai, Xia) and third-party rig converts to a glTF the Khronos
    validator accepts with no error and no warning."""
    node = ctx.tool("node")
    validator = os.path.join(ctx.source_dir, "tests", "tools", "gltf_validate.mjs")
    if not os.path.isdir(os.path.join(ctx.source_dir, "tests", "tools", "node_modules", "gltf-validator")):
        raise Failed(f"tests/tools/node_modules/gltf-validator missing: {INSTALL_HINT}")
    inputs = [ctx.body_model_bvh()]
    if ctx.has_shared():
        data = os.path.join(ctx.shared_dir, "data")
        inputs += sorted(glob.glob(os.path.join(data, "mocap", "*.bvh")))
        inputs += sorted(glob.glob(os.path.join(data, "rigs", "*.gl*")))
    jobs = [(path, ctx.out(os.path.splitext(os.path.basename(path))[0] + ".glb")) for path in inputs]
    jobs.append((ctx.body_model_bvh(), ctx.out("body-model.nomesh.glb"), "--no-mesh"))  # the skin without a mesh
    if ctx.has_shared():
        # The JSON + embedded-buffer variant of the same writer, and a rig mapped onto the body model.
        jobs.append((ctx.mocap("05_01.bvh"), ctx.out("05_01.gltf")))
        jobs.append((ctx.mocap("dataset-1_walk_normal_001.bvh"), ctx.out("bandai-body-model.glb"), "--body-model"))
    outputs = []
    for source, out, *extra in jobs:
        try:
            ctx.convert(source, out, options=extra)
            outputs.append(out)
        except Failed as error:
            ctx.fail(str(error))
    if outputs:
        result = ctx.run([node, validator, *outputs], check=False)
        if result.returncode != 0:
            ctx.fail(f"Khronos glTF-Validator reports errors or warnings on {len(outputs)} files",
                     (result.stdout + result.stderr).splitlines()[-40:])
        else:
            print(f"validated {len(outputs)} files: 0 errors, 0 warnings")
    ctx.need_shared()


def blender_bvh_roundtrip(ctx):
    inputs = [ctx.body_model_bvh()]
    if ctx.has_shared():
        inputs.append(ctx.mocap("05_01.bvh"))
    for bvh in inputs:
        stem = os.path.splitext(os.path.basename(bvh))[0]
        out_bvh, out_json = ctx.out(stem + ".bvh"), ctx.out(stem + ".json")
        ctx.convert(bvh, out_bvh, joints=out_json)
        _, n_frames = joints_file_facts(out_json)
        ctx.blender_check("check_bvh.py", out_bvh, out_json)  # the middle frame
        ctx.blender_check("check_bvh.py", out_bvh, out_json, "--frame", str(n_frames - 1))
    ctx.need_shared()


def worst_world_distance(joints_a, joints_b):
    """The largest distance (m) between the two joints files' world positions, None if they differ in shape."""
    a, b = (json.load(open(path)) for path in (joints_a, joints_b))
    if a["joints"] != b["joints"] or len(a["frames"]) != len(b["frames"]):
        return None
    return max(math.dist(p, q) for fa, fb in zip(a["frames"], b["frames"]) for p, q in zip(fa["world"], fb["world"]))


def convert_with_joints(ctx, bvh, out, options=()):
    """Converts bvh to out plus a joints file; (joint names, frame count) of what was written."""
    joints_path = os.path.splitext(out)[0] + ".joints.json"
    ctx.convert(bvh, out, joints=joints_path, options=options)
    names, n_frames = joints_file_facts(joints_path)
    _, bvh_frames, _ = bvh_facts(bvh)
    if n_frames != bvh_frames:
        ctx.fail(f"{os.path.basename(joints_path)}: {n_frames} frames, input has {bvh_frames}")
    return names, n_frames


def blender_glb_import(ctx):
    ctx.need_shared()
    bvh = ctx.mocap("05_01.bvh")
    glb = ctx.out("05_01.glb")
    names, n_frames = convert_with_joints(ctx, bvh, glb)
    _, _, fps = bvh_facts(bvh)
    ctx.blender_check("check_glb.py", glb, str(n_frames), str(len(names)), "--fps", f"{fps:.6f}")
    # Without the mesh the skin stays, so Blender still builds an armature (skin-less joints import as empties).
    bare = ctx.out("05_01.nomesh.glb")
    convert_with_joints(ctx, bvh, bare, options=("--no-mesh",))
    ctx.blender_check("check_glb.py", bare, str(n_frames), str(len(names)), "--no-mesh")


def fbx_roundtrip(ctx):
    ctx.need_shared()
    ctx.tool("blender", "VID2RIG_BLENDER")
    fbx = ctx.out("05_01.fbx")
    names, n_frames = convert_with_joints(ctx, ctx.mocap("05_01.bvh"), fbx)
    joints_path = os.path.splitext(fbx)[0] + ".joints.json"
    ctx.blender_check("check_fbx.py", fbx, str(n_frames), str(len(names)), "--joints", joints_path)
    ctx.blender_check("check_fbx.py", fbx, str(n_frames), str(len(names)), "--joints", joints_path,
                      "--frame", str(n_frames - 1))
    # Without the mesh: still an armature (Blender's FBX export needs one), now with no mesh.
    bare = ctx.out("05_01.nomesh.fbx")
    convert_with_joints(ctx, ctx.mocap("05_01.bvh"), bare, options=("--no-mesh",))
    ctx.blender_check("check_fbx.py", bare, str(n_frames), str(len(names)), "--no-mesh",
                      "--joints", os.path.splitext(bare)[0] + ".joints.json")
    # Read back by vid2rig itself (Assimp inside): validate passes both, and converting each FBX gives the
    # world positions its joints file has.
    result = ctx.run([ctx.vid2rig, "validate", fbx, bare], check=False)
    if result.returncode != 0 or result.stdout.count(": ok") != 2:
        ctx.fail("vid2rig validate does not pass our FBX files", (result.stdout + result.stderr).splitlines()[-5:])
    for path in (fbx, bare):
        back = os.path.splitext(path)[0] + ".back.json"
        ctx.convert(path, ctx.out(os.path.basename(path) + ".back.bvh"), joints=back)
        worst = worst_world_distance(os.path.splitext(path)[0] + ".joints.json", back)
        if worst is None or worst > 1e-3:
            ctx.fail(f"{os.path.basename(path)} read back by vid2rig: joints {worst} m from the joints file written with it")
    # End Sites (head top, toes, finger tips) ride in the glTF extras and the FBX bone properties: BVH -> FBX
    # -> BVH gives them back, for CMU's rig and for one whose root branches three ways.
    branching = ctx.out("branching.bvh")
    with open(branching, "w") as f:
        f.write(BRANCHING_BVH)
    for source in (ctx.mocap("05_01.bvh"), branching):
        stem = os.path.splitext(os.path.basename(source))[0]
        direct, via_fbx = ctx.out(stem + ".direct.bvh"), ctx.out(stem + ".sites.fbx")
        ctx.convert(source, direct)
        ctx.convert(source, via_fbx)
        back = ctx.out(stem + ".sites.back.bvh")
        ctx.convert(via_fbx, back)
        want, got = end_sites(direct), end_sites(back)
        worst = max((math.dist(a, b) for a, b in zip(want, got)), default=None)
        if len(want) != len(got) or worst is None or worst > 1e-4:
            ctx.fail(f"{stem}: End Sites through FBX: {len(got)} of {len(want)}, worst {worst} m", [want[:3], got[:3]])
    info = ctx.assimp_info(fbx)
    missing = missing_joints(names, info.nodes)
    if missing:
        ctx.fail(f"assimp info {os.path.basename(fbx)}: no node for bones {', '.join(missing)}")
    if info.counts.get("Animations") != 1:
        ctx.fail(f"assimp info {os.path.basename(fbx)}: {info.counts.get('Animations')} animations, expected 1")


def assimp_cli_reads_ours(ctx):
    ctx.need_shared()
    for ext in (".bvh", ".glb"):
        path = ctx.out("05_01" + ext)
        names, _ = convert_with_joints(ctx, ctx.mocap("05_01.bvh"), path)
        info = ctx.assimp_info(path)
        label = f"assimp info {os.path.basename(path)}"
        missing = missing_joints(names, info.nodes)
        if missing:
            ctx.fail(f"{label}: no node for joints {', '.join(missing)}")
        if info.counts.get("Animations") != 1:
            ctx.fail(f"{label}: {info.counts.get('Animations')} animations, expected 1")
        # One channel per animated joint: every joint has a rotation channel in both formats.
        if info.counts.get("Animation Channels") != len(names):
            ctx.fail(f"{label}: {info.counts.get('Animation Channels')} animation channels, "
                     f"expected {len(names)} (one per joint)")
        if ext == ".bvh":
            joints = [n for n in info.nodes if not n.startswith("EndSite_")]
            if len(joints) != len(names):
                ctx.fail(f"{label}: {len(joints)} joint nodes, expected {len(names)}")


def broken_copies(ctx):
    """Damaged copies of shared files, each a defect vid2rig validate must report."""
    data = os.path.join(ctx.shared_dir, "data")
    with open(os.path.join(data, "mocap", "05_01.bvh"), "rb") as f:
        bvh = f.read()
    with open(os.path.join(data, "rigs", "CesiumMan.glb"), "rb") as f:
        glb = f.read()
    with open(os.path.join(data, "rigs", "SimpleSkin.gltf")) as f:
        gltf = json.load(f)

    broken = {}
    broken["truncated.bvh"] = bvh[:len(bvh) * 2 // 3]  # mid-line, frames missing
    lines = bvh.decode().split("\n")
    motion = lines.index(next(l for l in lines if l.startswith("Frame Time:"))) + 1
    middle = motion + (len(lines) - motion) // 2
    lines[middle] = lines[middle].rsplit(None, 1)[0]  # one value short
    broken["missing_value.bvh"] = "\n".join(lines).encode()
    zeroed = bytearray(glb)
    zeroed[40:200] = bytes(160)  # inside the JSON chunk
    broken["zeroed.glb"] = bytes(zeroed)
    broken["truncated.glb"] = glb[:len(glb) // 2]
    gltf["accessors"][0]["count"] *= 1000  # far past its buffer view
    broken["bad_accessor_count.gltf"] = json.dumps(gltf).encode()

    paths = []
    for name, content in broken.items():
        paths.append(ctx.out(name))
        with open(paths[-1], "wb") as f:
            f.write(content)
    return paths


def validate_shared_files(ctx):
    ctx.need_shared()
    data = os.path.join(ctx.shared_dir, "data")
    good = sorted(glob.glob(os.path.join(data, "rigs", "*.gl*")) + glob.glob(os.path.join(data, "mocap", "*.bvh")))
    result = ctx.run([ctx.vid2rig, "validate", *good], check=False)
    if result.returncode != 0:
        ctx.fail(f"vid2rig validate exits {result.returncode} on the {len(good)} shared rigs and clips",
                 (result.stdout + result.stderr).splitlines()[:40])
    bad = broken_copies(ctx)
    for path in bad:
        result = ctx.run([ctx.vid2rig, "validate", path], check=False)
        output = (result.stdout + result.stderr).strip()
        if result.returncode == 0:
            ctx.fail(f"vid2rig validate exits 0 on broken {os.path.basename(path)}")
        elif not output:
            ctx.fail(f"vid2rig validate prints nothing on broken {os.path.basename(path)}")
        elif result.returncode < 0:
            ctx.fail(f"vid2rig validate killed by signal {-result.returncode} on {os.path.basename(path)}")
    # All at once: non-zero, and every broken file named in the report.
    result = ctx.run([ctx.vid2rig, "validate", *bad, good[0]], check=False)
    output = result.stdout + result.stderr
    if result.returncode == 0:
        ctx.fail("vid2rig validate exits 0 on a list of broken files")
    unnamed = [os.path.basename(p) for p in bad if os.path.basename(p) not in output]
    if unnamed:
        ctx.fail(f"vid2rig validate on several files names no defect of {', '.join(unnamed)}",
                 output.splitlines()[:20])


# The contract's 16-joint body model in a T-pose (metres): (name, parent, offset from the parent, end site).
BODY_MODEL_T_POSE = (
    ("Abdomen", None, (0, 0, 0), None), ("Chest", "Abdomen", (0, 0.25, 0), None),
    ("Neck", "Chest", (0, 0.25, 0), None), ("Head", "Neck", (0, 0.1, 0), (0, 0.12, 0)),
    ("LeftShoulder", "Chest", (0.18, 0.2, 0), None), ("LeftElbow", "LeftShoulder", (0.28, 0, 0), None),
    ("LeftWrist", "LeftElbow", (0.25, 0, 0), (0.08, 0, 0)),
    ("RightShoulder", "Chest", (-0.18, 0.2, 0), None), ("RightElbow", "RightShoulder", (-0.28, 0, 0), None),
    ("RightWrist", "RightElbow", (-0.25, 0, 0), (-0.08, 0, 0)),
    ("LeftHip", "Abdomen", (0.1, -0.1, 0), None), ("LeftKnee", "LeftHip", (0, -0.42, 0), None),
    ("LeftAnkle", "LeftKnee", (0, -0.4, 0), (0, -0.05, 0.12)),
    ("RightHip", "Abdomen", (-0.1, -0.1, 0), None), ("RightKnee", "RightHip", (0, -0.42, 0), None),
    ("RightAnkle", "RightKnee", (0, -0.4, 0), (0, -0.05, 0.12)))


def body_model_bvh_text(n_frames=10):
    """A small body-model BVH whose joints bend a little each frame; needs no ../shared. The root's
    OFFSET is 0: Blender and Assimp take root position channels as absolute, bvhfk.py adds the OFFSET."""
    def joint(name, depth):
        _, parent, offset, end = next(j for j in BODY_MODEL_T_POSE if j[0] == name)
        pad = "  " * depth
        channels = ("6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if parent is None
                    else "3 Zrotation Xrotation Yrotation")
        lines = [f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}", f"{pad}{{",
                 f"{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}", f"{pad}  CHANNELS {channels}"]
        for child in (j[0] for j in BODY_MODEL_T_POSE if j[1] == name):
            lines += joint(child, depth + 1)
        if end:
            lines += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {end[0]} {end[1]} {end[2]}", f"{pad}  }}"]
        return lines + [f"{pad}}}"]

    frames = []
    for f in range(n_frames):
        values = [0.05 * f, 1.0, 0.0, 0.0, 0.0, 2.0 * f] + [float(f), 0.5 * f, 0.0] * (len(BODY_MODEL_T_POSE) - 1)
        frames.append(" ".join(f"{v:g}" for v in values))
    # Written in DFS order, the order BODY_MODEL_T_POSE's channels are listed in.
    return "\n".join(["HIERARCHY", *joint("Abdomen", 0), "MOTION", f"Frames: {n_frames}",
                      "Frame Time: 0.0333333", *frames]) + "\n"


def fbx_without_blender(ctx):
    bvh = ctx.out("body_model.bvh")
    with open(bvh, "w") as f:
        f.write(body_model_bvh_text())
    out_dir = ctx.out("out")
    os.makedirs(out_dir)
    fbx = os.path.join(out_dir, "x.fbx")
    empty_bin = ctx.out("empty-bin")  # PATH with nothing on it: no blender to find
    os.makedirs(empty_bin)
    env = {k: v for k, v in os.environ.items() if k != "VID2RIG_BLENDER"}
    env["PATH"] = empty_bin
    result = ctx.run([ctx.vid2rig, "convert", bvh, "-o", fbx], check=False, env=env)
    output = result.stdout + result.stderr
    if result.returncode == 0:
        ctx.fail("vid2rig convert to .fbx without Blender exits 0")
    for phrase in ("Blender", "apt-get install blender"):
        if phrase not in output:
            ctx.fail(f"vid2rig convert to .fbx without Blender does not say {phrase!r}", output.splitlines()[:10])
    left = os.listdir(out_dir)
    if left:
        ctx.fail(f"vid2rig convert to .fbx without Blender left {', '.join(left)} behind")


def interrupted_fbx_export(ctx):
    """Ctrl-C during a long FBX export (Blender runs for seconds) leaves nothing behind: no hidden temporary
    beside the outputs, no scratch folder in $TMPDIR, the older output untouched; and vid2rig dies of the
    signal, as a shell expects (docs/errors.md). Ctrl-C reaches Blender too, as in a terminal, so this does
    not show that vid2rig stops it: RemovedOnSignalDeathTest.TheRunningChildIsStoppedFirst does."""
    bvh = ctx.out("body_model.bvh")
    with open(bvh, "w") as f:
        f.write(body_model_bvh_text())
    out_dir, tmp_dir = ctx.out("out"), ctx.out("tmp")
    os.makedirs(out_dir)
    os.makedirs(tmp_dir)
    old_bvh = os.path.join(out_dir, "x.bvh")
    with open(old_bvh, "w") as f:
        f.write("precious\n")
    # A Blender that says it started, then works for a long time (and would write into its scratch).
    started = ctx.out("blender-started")
    fake = ctx.out("fake-blender")
    with open(fake, "w") as f:
        f.write(f"#!/bin/sh\necho $$ > '{started}'\nexec sleep 60\n")
    os.chmod(fake, 0o755)
    env = dict(os.environ, VID2RIG_BLENDER=fake, TMPDIR=tmp_dir)
    # Its own session, so that the signal goes to its group only; SIGINT at its default, for ctest may run
    # in the background of a script, which ignores it.
    process = subprocess.Popen([ctx.vid2rig, "convert", bvh, "-o", old_bvh, "-o", os.path.join(out_dir, "x.fbx")],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))

    def kill_group():  # nothing left running when a check fails
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait()
    deadline = time.time() + 60
    while not os.path.exists(started) and process.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    if not os.path.exists(started):
        kill_group()
        ctx.fail("the fake Blender never started", process.stderr.read().decode().splitlines()[-3:])
        return
    time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C does: the whole foreground group
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        kill_group()
        ctx.fail("vid2rig did not end within 20 s of Ctrl-C")
        return
    if process.returncode != -signal.SIGINT:
        ctx.fail(f"vid2rig ended with {process.returncode} after Ctrl-C, not by SIGINT")
    left = os.listdir(out_dir)
    if sorted(left) != ["x.bvh"]:
        ctx.fail(f"Ctrl-C left {', '.join(n for n in left if n != 'x.bvh')} beside the outputs")
    if open(old_bvh).read() != "precious\n":
        ctx.fail("Ctrl-C replaced the older x.bvh")
    if os.listdir(tmp_dir):
        ctx.fail(f"Ctrl-C left {', '.join(os.listdir(tmp_dir))} in TMPDIR")
    blender_pid = int(open(started).read())
    try:
        os.kill(blender_pid, 0)
        ctx.fail("Blender still runs after Ctrl-C")
        os.kill(blender_pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def cli_refusals(ctx):
    """Bad input gets one clear line on stderr and its documented exit code; nothing is written, and an
    existing output is never destroyed (docs/errors.md), by convert or synth."""
    bvh = ctx.body_model_bvh()
    ffmpeg = ctx.tool("ffmpeg")
    empty_video = ctx.out("empty-room.mp4")  # a clip with nobody in it
    ctx.run([ffmpeg, "-loglevel", "error", "-f", "lavfi", "-i", "color=c=gray:s=320x240:d=1", "-r", "10",
             "-pix_fmt", "yuv420p", empty_video])
    one_frame = ctx.out("one-frame.mp4")
    ctx.run([ctx.vid2rig, "synth", bvh, "-o", one_frame, "--truth", ctx.out("one.truth.json"), "--frames", "1",
             "--size", "320x240"])
    with open(ctx.out("not-a-video.mp4"), "w") as f:
        f.write("this is text\n")
    open(ctx.out("empty.bvh"), "w").close()
    shutil.copy(bvh, ctx.out("take.bvh.bak"))  # FFmpeg's tty demuxer would play it as a video of its text
    os.mkfifo(ctx.out("pipe.mp4"))  # without --live it would wait for a second writer for ever
    precious = ctx.out("precious.bvh")
    with open(precious, "w") as f:
        f.write("precious\n")
    cases = [
        ("missing input", [ctx.out("missing.bvh"), "-o", ctx.out("a.bvh")], 3),
        ("empty input", [ctx.out("empty.bvh"), "-o", ctx.out("a.bvh")], 3),
        ("not a video", [ctx.out("not-a-video.mp4"), "-o", ctx.out("a.bvh")], 3),
        ("one-frame clip", [one_frame, "-o", ctx.out("a.bvh")], 3),
        ("no person in view", [empty_video, "-o", precious], 4),
        ("unknown output format", [bvh, "-o", ctx.out("a.xyz")], 2),
        ("no output", [bvh], 2),
        ("missing output folder", [bvh, "-o", ctx.out("nowhere/a.bvh")], 5),
        ("unwritable output", [bvh, "-o", "/proc/vid2rig-test.bvh"], 5),
        ("bad option value", [bvh, "-o", ctx.out("a.bvh"), "--subject-height", "17"], 2),
        ("clip longer than --max-frames", [empty_video, "-o", precious, "--max-frames", "4"], 3),
        ("frames larger than --max-size", [empty_video, "-o", precious, "--max-size", "200"], 3),
        ("an output option no output reads", [bvh, "-o", ctx.out("a.bvh"), "--no-mesh"], 2),
        ("a mocap file as a URL", ["https://example.org/walk.bvh", "-o", ctx.out("a.bvh")], 2),
        ("an image sequence with no images", [ctx.out("frames/%04d.png"), "-o", ctx.out("a.bvh")], 3),
        ("a mocap file with an extension we do not read", [ctx.out("take.bvh.bak"), "-o", precious], 3),
        ("a pipe without --live", [ctx.out("pipe.mp4"), "-o", precious], 2),
    ]
    # synth: the video, truth and plate are all written or none is.
    precious_video = ctx.out("precious.mp4")
    with open(precious_video, "w") as f:
        f.write("precious\n")
    synth_cases = [
        ("synth: missing truth folder", [bvh, "-o", precious_video, "--truth", ctx.out("nowhere/t.json"),
                                         "--background-plate", ctx.out("a.png"), "--frames", "3"], 5),
        ("synth: unknown video format", [bvh, "-o", ctx.out("a.mkv"), "--frames", "3"], 2),
        # Renders the whole video to its temporary, then cannot write the truth: nothing may be left.
        ("synth: unwritable truth", [bvh, "-o", precious_video, "--truth", "/proc/vid2rig-test.truth.json",
                                     "--frames", "3"], 5),
        ("synth: video and truth the same file", [bvh, "-o", ctx.out("a.mp4"), "--truth", ctx.out("a.mp4"),
                                                  "--frames", "3"], 2),
        ("synth: the plate not an image", [bvh, "-o", ctx.out("a.mp4"), "--background-plate", ctx.out("a.plate.mp4"),
                                           "--frames", "3"], 2),
        ("synth: the output is the mocap", [bvh, "-o", ctx.out("a.mp4"), "--truth", bvh, "--frames", "3"], 2),
    ]
    hints = {"clip longer than --max-frames": "--max-frames", "frames larger than --max-size": "--max-size"}
    for command, (label, args, code) in [("convert", c) for c in cases] + [("synth", c) for c in synth_cases]:
        result = ctx.run([ctx.vid2rig, command, *args], check=False, timeout=120)
        lines = [l for l in result.stderr.splitlines() if l.strip()]
        if result.returncode != code:
            ctx.fail(f"{label}: exit {result.returncode}, expected {code}", lines[-3:])
        if len(lines) != 1 or not lines[0].startswith("vid2rig: "):
            ctx.fail(f"{label}: expected one 'vid2rig: ...' line on stderr", lines[:5])
        elif label in hints and hints[label] not in lines[0]:
            ctx.fail(f"{label}: the message does not say to raise {hints[label]}", lines)
    left = [n for n in os.listdir(ctx.work_dir) if n.startswith(("a.", ".a.", ".precious"))]
    if left:
        ctx.fail(f"failed conversions left {', '.join(left)} behind")
    for path in (precious, precious_video):
        if open(path).read() != "precious\n":
            ctx.fail(f"a failed command destroyed the existing {os.path.basename(path)}")
    # eval scores the frames both have, and says so when the counts differ.
    result = ctx.run([ctx.vid2rig, "eval", "--truth", ctx.out("one.truth.json"), bvh], check=False)
    if result.returncode != 0 or "only the first 1 are scored" not in result.stderr:
        ctx.fail(f"eval of a longer result: exit {result.returncode}, no warning", result.stderr.splitlines()[-3:])


def truncated_video(ctx):
    """A video cut off mid-stream converts what is readable, says so on stderr, and still writes a valid rig."""
    # MP4 with its index (moov) first, as streaming encoders write it: the frames before the cut decode.
    sample = ctx.out("walk-faststart.mp4")
    ctx.run([ctx.tool("ffmpeg"), "-loglevel", "error", "-y", "-i", os.path.join(ctx.source_dir, "samples", "walk.mp4"),
             "-c", "copy", "-movflags", "+faststart", sample])
    with open(sample, "rb") as f:
        data = f.read()
    cut = ctx.out("walk-cut.mp4")
    with open(cut, "wb") as f:
        f.write(data[:len(data) * 3 // 5])
    frames_in_sample = video_frame_count(ctx, sample)
    bvh, joints = ctx.out("walk-cut.bvh"), ctx.out("walk-cut.json")
    result = ctx.run([ctx.vid2rig, "convert", cut, "-o", bvh, "--joints", joints, "--background",
                      os.path.join(ctx.source_dir, "samples", "walk.background.png")], check=False, timeout=300)
    if result.returncode != 0:
        raise Failed(f"the truncated clip is refused (exit {result.returncode})", result.stderr.splitlines()[-5:])
    if not re.search(r"truncated|ends early", result.stderr):
        ctx.fail("no warning that the video is truncated", result.stderr.splitlines()[-5:])
    _, frames, _ = bvh_facts(bvh)
    if not 2 <= frames < frames_in_sample:
        ctx.fail(f"the BVH has {frames} frames; expected fewer than the whole clip's {frames_in_sample}")
    if joints_file_facts(joints)[1] != frames:
        ctx.fail("the joints file and the BVH disagree on the frame count")
    check = ctx.run([ctx.vid2rig, "validate", bvh, joints], check=False)
    if check.returncode != 0:
        ctx.fail("vid2rig validate rejects the output of a truncated clip", check.stdout.splitlines()[:10])
    # With the index at the end (OpenCV's and many cameras' default), a cut file has no index: nothing is
    # decodable, and the refusal says what may be wrong.
    with open(os.path.join(ctx.source_dir, "samples", "walk.mp4"), "rb") as f:
        data = f.read()
    cut = ctx.out("walk-cut-no-index.mp4")
    with open(cut, "wb") as f:
        f.write(data[:len(data) * 3 // 5])
    result = ctx.run([ctx.vid2rig, "convert", cut, "-o", ctx.out("no-index.bvh")], check=False)
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    if result.returncode != 3 or len(lines) != 1 or "cut off" not in lines[0]:
        ctx.fail(f"a cut MP4 without its index: exit {result.returncode}, expected 3 and one line saying it may "
                 "be cut off", lines[:3])
    if os.path.exists(ctx.out("no-index.bvh")):
        ctx.fail("a refused conversion wrote its output")


def video_frame_count(ctx, video):
    """Frames in a video, counted by decoding it (ffprobe)."""
    result = ctx.run([ctx.tool("ffprobe"), "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                      "stream=nb_read_frames", "-of", "csv=p=0", video])
    return int(result.stdout.strip())


def several_people(ctx):
    """The shared outdoor clip has several people: the largest is followed, stderr says so, and every frame
    of the video gets a BVH frame."""
    ctx.need_shared()
    clip = os.path.join(ctx.shared_dir, "data", "video", "two-people-outdoor.mp4")
    bvh, joints = ctx.out("two-people.bvh"), ctx.out("two-people.json")
    result = ctx.run([ctx.vid2rig, "convert", clip, "-o", bvh, "--joints", joints], check=False, timeout=600)
    if result.returncode != 0:
        raise Failed(f"exit {result.returncode}", result.stderr.splitlines()[-5:])
    if not re.search(r"\d+ people in view; following the largest", result.stderr):
        ctx.fail("stderr does not say that several people are in view and which one is followed",
                 result.stderr.splitlines()[:5])
    _, frames, _ = bvh_facts(bvh)
    expected = video_frame_count(ctx, clip)
    if frames != expected or joints_file_facts(joints)[1] != expected:
        ctx.fail(f"{frames} BVH frames for a {expected}-frame clip")


def progress_on_a_terminal(ctx):
    """On a terminal, a video conversion shows one progress line that counts the frames and is cleared
    before the summary; in a pipe or a log, stderr has no progress at all (docs/errors.md)."""
    bvh = ctx.body_model_bvh()
    clip, plate = ctx.out("clip.mp4"), ctx.out("clip.plate.png")
    ctx.run([ctx.vid2rig, "synth", bvh, "-o", clip, "--truth", ctx.out("clip.truth.json"), "--frames", "20",
             "--size", "320x240", "--background-plate", plate])
    args = [ctx.vid2rig, "convert", clip, "-o", ctx.out("clip.bvh"), "--background", plate, "--facing", "front"]
    piped = ctx.run(args, check=False, env=dict(os.environ, TERM="xterm"))
    if piped.returncode != 0:
        raise Failed(f"exit {piped.returncode}", piped.stderr.splitlines()[-3:])
    if "\r" in piped.stderr or "frame 1" in piped.stderr:
        ctx.fail("progress went to a pipe", piped.stderr.splitlines()[:3])
    leader, follower = pty.openpty()
    # A terminal that can clear a line (ctest may run with no TERM at all, which shows no progress).
    process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=follower,
                               env=dict(os.environ, TERM="xterm"))
    os.close(follower)
    seen = b""
    deadline = time.time() + 240
    while time.time() < deadline:  # read as it comes: a full pty buffer would block the program
        if not select.select([leader], [], [], 1.0)[0]:
            continue
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # EIO: the program closed its end
            break
        if not chunk:
            break
        seen += chunk
    os.close(leader)
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()
        raise Failed("vid2rig on a terminal did not finish within 240 s")
    if process.returncode != 0:
        raise Failed(f"exit {process.returncode} on a terminal", seen.decode(errors="replace").splitlines()[-3:])
    text = seen.decode(errors="replace")
    if not re.search(r"\rvid2rig: tracking: frame \d+ of 20", text):
        ctx.fail("no 'tracking: frame N of 20' progress on a terminal", [repr(text[:200])])
    summary = text.find("vid2rig: 20 frames;")
    if summary < 0 or not text[:summary].endswith("\r\x1b[K"):
        ctx.fail("the progress line is not cleared before the summary", [repr(text[max(0, summary - 80):summary + 40])])


def cli_help(ctx):
    for args, formats in ((["--help"], FORMATS), (["convert", "--help"], FORMATS), (["validate", "--help"], FORMATS)):
        label = "vid2rig " + " ".join(args)
        result = ctx.run([ctx.vid2rig, *args], check=False)
        if result.returncode != 0:
            ctx.fail(f"{label} exits {result.returncode}")
        text = (result.stdout + result.stderr).lower()
        missing = [f for f in formats if not re.search(rf"\b{f}\b", text)]
        if missing:
            ctx.fail(f"{label} does not list {', '.join(missing)}")


TESTS = {t.__name__: t for t in (khronos_validator_foreign_files, blender_bvh_roundtrip, blender_glb_import,
                                 fbx_roundtrip, assimp_cli_reads_ours, validate_shared_files,
                                 fbx_without_blender, interrupted_fbx_export, cli_refusals, truncated_video,
                                 several_people, progress_on_a_terminal, cli_help)}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--vid2rig", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--shared-dir", required=True)
    parser.add_argument("--work-dir", required=True)
    parser.add_argument("test", choices=sorted(TESTS))
    args = parser.parse_args()
    ctx = Context(args)
    shutil.rmtree(ctx.work_dir, ignore_errors=True)
    os.makedirs(ctx.work_dir)
    try:
        TESTS[args.test](ctx)
    except Failed as error:
        ctx.fail(str(error))
    if ctx.failures:
        print(f"{len(ctx.failures)} check(s) failed")
        return 1
    print("PASSED")
    return 0


if __name__ == "__main__":
    sys.exit(main())

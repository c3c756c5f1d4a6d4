#!/usr/bin/python3
"""Accuracy report: converts benchmark clips with vid2rig, scores them with shared/tools/score.py and writes
docs/accuracy.md with its pictures (docs/accuracy/*.png).

  tests/bench/accuracy.py [--vid2rig build/converter/vid2rig] [--shared ../shared] [--work build/bench]
                          [--clips dribble,jump,...] [--groups synthetic,sweep,pose2sim] [--reuse]
                          [--markdown docs/accuracy.md] [--pictures docs/accuracy]

Clips (paths relative to the repository root; run from anywhere):
  synthetic  the shared rendered clips (../shared/data/synthetic), --facing front, with their
             NAME.background.png plate (walk-across has none: its background is estimated);
  sweep      clips this script renders with `vid2rig synth` from shared CMU (05_*, 06_*) and Xia mocap:
             camera yaw 0-45 deg, start-pose arm angle 10-90 deg, orthographic and perspective, 640x480,
             at most 120 frames, converted with the plate synth writes (--background-plate);
  pose2sim   the Pose2Sim balancing trial: cam01 (--facing front, no plate) and cam03 (--facing back,
             cam03_background.png), both --subject-height 1.72, against the triangulated .trc projected
             into each camera (tests/bench/pose2sim_truth.py).
Per clip: score.py's metrics; the same hip-centred MPJPE of the joints file's world positions, as they
are and with every depth set to 0 ("flat", what depth recovery must beat); the 2D error of all 16
joints (for the paper's Table 1) and per frame; conversion time. One JSON line per clip on stdout and
WORK/accuracy.json. With --markdown, the part of the file between the generated:begin/end markers is
rewritten (hand-written prose around it is kept); a missing file gets a short template.
--reuse skips conversions whose outputs are newer than the vid2rig binary (to iterate on the report).
"""
import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

JOINTS = ["abdomen", "chest", "neck", "head", "left_shoulder", "left_elbow", "left_wrist", "right_shoulder",
          "right_elbow", "right_wrist", "left_hip", "left_knee", "left_ankle", "right_hip", "right_knee",
          "right_ankle"]
PARENTS = [-1, 0, 1, 2, 1, 4, 5, 1, 7, 8, 0, 10, 11, 0, 13, 14]  # skeleton/body_model.h kParents
TRACKED = [j for j in JOINTS if j not in ("abdomen", "chest")]
TI = [JOINTS.index(j) for j in TRACKED]

# The paper's Table 1: max 2D error rate (%) over 10 frames sampled every 50, by its joint number.
PAPER_TABLE1 = {1: 4.3, 2: 4.57, 3: 3.51, 5: 2.74, 6: 2.11, 7: 3.06, 10: 3.8, 12: 2.66, 14: 3.50, 15: 2.07}

# (name, mocap, camera, yaw deg, arm angle deg, seed). Frames: at most SWEEP_FRAMES at 30 fps.
SWEEP = [
    ("sweep-cmu05_01-ortho-yaw0-arm10", "05_01", "ortho", 0, 10, 11),
    ("sweep-cmu06_04-ortho-yaw15-arm30", "06_04", "ortho", 15, 30, 12),
    ("sweep-cmu05_02-persp-yaw30-arm45", "05_02", "perspective", 30, 45, 13),
    ("sweep-cmu06_15-persp-yaw0-arm90", "06_15", "perspective", 0, 90, 14),
    ("sweep-cmu05_12-ortho-yaw45-arm60", "05_12", "ortho", 45, 60, 15),
    ("sweep-cmu06_01-persp-yaw20-arm20", "06_01", "perspective", 20, 20, 16),  # 8 m away: walks toward it
    ("sweep-xia-neutral_01-ortho-yaw30-arm75", "neutral_01_000", "ortho", 30, 75, 17),
    ("sweep-xia-depressed_18-persp-yaw10-arm40", "depressed_18_000", "perspective", 10, 40, 18),
    ("sweep-xia-old_13-ortho-yaw0-arm50", "old_13_000", "ortho", 0, 50, 19),
    ("sweep-xia-neutral_16-persp-yaw45-arm15", "neutral_16_000", "perspective", 45, 15, 20),
]
SWEEP_FRAMES = 120

TARGETS_TEXT = """Targets (issues 3 and 4): first-frame worst joint ≤ 3.0 % on every synthetic clip; 2D mean ≤ 1.5 %
and p95 ≤ 4 %; the paper's protocol (worst of every 50th frame) ≤ 4.57 % for every joint; PA-MPJPE
≤ 70 mm on synthetic clips and ≤ 100 mm on Pose2Sim; MPJPE lower than the flat z = 0 baseline."""


def clip_list(shared, work):
    syn = os.path.join(shared, "data", "synthetic")
    out = []
    for name in ["dribble", "byebye", "jump", "walk-perspective", "walk-across"]:
        plate = os.path.join(syn, name + ".background.png")
        out.append({"name": name, "group": "synthetic", "video": os.path.join(syn, name + ".mp4"),
                    "truth": os.path.join(syn, name + ".truth.json"),
                    "args": ["--facing", "front"] + (["--background", plate] if os.path.exists(plate) else []),
                    "note": "shared" + ("" if os.path.exists(plate) else ", no plate")})
    mocap = os.path.join(shared, "data", "mocap")
    for name, source, camera, yaw, arm, seed in SWEEP:
        base = os.path.join(work, "sweep", name)
        out.append({"name": name, "group": "sweep", "video": base + ".mp4", "truth": base + ".truth.json",
                    "args": ["--facing", "front", "--background", base + ".plate.png"],
                    "synth": ["synth", os.path.join(mocap, source + ".bvh"), "-o", base + ".mp4", "--truth",
                              base + ".truth.json", "--background-plate", base + ".plate.png", "--camera", camera,
                              "--yaw", str(yaw), "--arm-angle", str(arm), "--size", "640x480", "--frames",
                              str(SWEEP_FRAMES), "--seed", str(seed)] + (["--distance", "8"] if source == "06_01" else []),
                    "note": f"{source}, {'persp' if camera == 'perspective' else 'ortho'}, yaw {yaw}°, arms {arm}°"
                            + (", 8 m" if source == "06_01" else "")})
    p2s = os.path.join(shared, "data", "video", "pose2sim-balancing")
    for cam, facing, plate in [("cam01", "front", None), ("cam03", "back", "cam03_background.png")]:
        out.append({"name": "pose2sim-" + cam, "group": "pose2sim", "video": os.path.join(p2s, cam + ".mp4"),
                    "truth": os.path.join(work, "pose2sim-" + cam + ".truth.json"), "camera": cam, "facing": facing,
                    "args": ["--facing", facing, "--subject-height", "1.72"] +
                            (["--background", os.path.join(p2s, plate)] if plate else []),
                    "note": f"real, --facing {facing}" + (", plate" if plate else ", no plate")})
    return out


def video_size(path):
    out = subprocess.run(["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height",
                          "-of", "csv=p=0", path], capture_output=True, text=True, check=True).stdout
    w, h = out.strip().split(",")[:2]
    return int(w), int(h)


def newer(path, than):
    return os.path.exists(path) and os.path.getmtime(path) >= than


def prepare_truth(clip, vid2rig, shared):
    """Renders a sweep clip or projects the Pose2Sim markers, unless already there."""
    if "synth" in clip and not (os.path.exists(clip["video"]) and os.path.exists(clip["truth"])):
        os.makedirs(os.path.dirname(clip["video"]), exist_ok=True)
        subprocess.run([vid2rig] + clip["synth"], check=True, capture_output=True, text=True)
        # Mocap that walks out of the picture is cut where it leaves: the sweep measures the camera and the
        # start pose, not joints off the image.
        in_view = frames_in_view(json.load(open(clip["truth"])))
        if in_view < SWEEP_FRAMES and in_view < len(json.load(open(clip["truth"]))["frames"]):
            frames = clip["synth"].index("--frames") + 1
            subprocess.run([vid2rig] + clip["synth"][:frames] + [str(in_view)] + clip["synth"][frames + 1:], check=True,
                           capture_output=True, text=True)
    if clip["group"] == "pose2sim" and not newer(clip["truth"], os.path.getmtime(os.path.join(HERE, "pose2sim_truth.py"))):
        p2s = os.path.dirname(clip["video"])
        w, h = video_size(clip["video"])
        subprocess.run([sys.executable, os.path.join(HERE, "pose2sim_truth.py"),
                        os.path.join(p2s, "S00_P00_T01_BalancingTrial_0-100.trc"), os.path.join(p2s, "Calib_qualisys.toml"),
                        "cam_" + clip["camera"][3:], str(w), str(h), clip["truth"], clip["facing"]], check=True)


def frames_in_view(truth, margin=0.01):
    """Frames before the first one with a joint outside the image (less a margin of max(W, H))."""
    m = margin * max(truth["width"], truth["height"])
    for f, frame in enumerate(truth["frames"]):
        uv = np.array(frame["2d"])
        if (uv[:, 0] < m).any() or (uv[:, 1] < m).any() or (uv[:, 0] > truth["width"] - m).any() or \
                (uv[:, 1] > truth["height"] - m).any():
            return f
    return len(truth["frames"])


def hip_centred(points):
    return points - 0.5 * (points[TRACKED.index("left_hip")] + points[TRACKED.index("right_hip")])


def procrustes(X, Y):
    """score.py's procrustes: X (n,3) aligned to Y with scale, rotation (no reflection), translation."""
    mx, my = X.mean(0), Y.mean(0)
    X0, Y0 = X - mx, Y - my
    nx, ny = np.linalg.norm(X0), np.linalg.norm(Y0)
    if nx < 1e-9:
        return X
    U, S, Vt = np.linalg.svd(X0.T @ Y0 / (nx * ny))
    D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    return (S * np.diag(D)).sum() * ny / nx * X0 @ (U @ D @ Vt) + my


def joint_analysis(truth, res):
    """Metrics score.py does not give, from the joints file: world MPJPE as written and flat, per frame
    and per joint; 2D error of all 16 joints per frame."""
    rj = [res["joints"].index(j) for j in JOINTS]
    n = min(len(truth["frames"]), len(res["frames"]))
    size = max(truth["width"], truth["height"])
    e3, flat, e2 = [], [], []
    for f in range(n):
        G = np.array(truth["frames"][f]["3d"], dtype=float)
        P = np.array(res["frames"][f]["world"], dtype=float)[rj]
        Gc = hip_centred(G[TI])
        e3.append(np.linalg.norm(Gc - hip_centred(P[TI]), axis=1))
        P0 = P[TI].copy()
        P0[:, 2] = 0
        flat.append(np.linalg.norm(Gc - hip_centred(P0), axis=1))
        g2 = np.array(truth["frames"][f]["2d"], dtype=float)
        p2 = np.array(res["frames"][f]["image"], dtype=float)[rj]
        e2.append(np.linalg.norm(g2 - p2, axis=1) / size)
    e3, flat, e2 = 1000 * np.array(e3), 1000 * np.array(flat), 100 * np.array(e2)
    return {"world_mpjpe_mm": round(float(e3.mean()), 1), "flat_mpjpe_mm": round(float(flat.mean()), 1),
            "world_mpjpe_mm_per_joint": {j: round(float(e3[:, k].mean()), 1) for k, j in enumerate(TRACKED)},
            "flat_mpjpe_mm_per_joint": {j: round(float(flat[:, k].mean()), 1) for k, j in enumerate(TRACKED)},
            "err2d_max_pct_every50_all16": {j: round(float(e2[::50, k].max()), 2) for k, j in enumerate(JOINTS)},
            "series_err2d_mean_pct": [round(float(v), 3) for v in e2[:, TI].mean(1)],
            "series_err2d_max_pct": [round(float(v), 3) for v in e2[:, TI].max(1)],
            "series_mpjpe_mm": [round(float(v), 1) for v in e3.mean(1)],
            "series_flat_mpjpe_mm": [round(float(v), 1) for v in flat.mean(1)]}


def run_clip(clip, args, binary_time):
    base = os.path.join(args.work, clip["name"])
    bvh, joints = base + ".bvh", base + ".json"
    prepare_truth(clip, args.vid2rig, args.shared)
    entry = {"clip": clip["name"], "group": clip["group"], "note": clip["note"], "truth": clip["truth"],
             "joints_file": joints}
    timing = base + ".timing.json"
    fresh = max(binary_time, os.path.getmtime(clip["video"]))  # the truth does not change the conversion
    if args.reuse and newer(bvh, fresh) and newer(joints, fresh) and os.path.exists(timing):
        entry.update(json.load(open(timing)))
        entry["reused"] = True
    else:
        command = [args.vid2rig, "convert", clip["video"], "-o", bvh, "--joints", joints] + clip["args"]
        for stale in (bvh, joints):
            if os.path.exists(stale):
                os.remove(stale)
        start = time.time()
        run = subprocess.run(command, capture_output=True, text=True)
        seconds = time.time() - start
        record = {"seconds": round(seconds, 1), "exit": run.returncode, "stderr": run.stderr.strip().splitlines()[-3:],
                  "command": " ".join(os.path.relpath(c, ROOT) if os.path.exists(c) else c for c in command)}
        json.dump(record, open(timing, "w"))
        entry.update(record)
    if entry["exit"] != 0:
        return entry
    score = subprocess.run([sys.executable, os.path.join(args.shared, "tools", "score.py"), clip["truth"], bvh, joints],
                           capture_output=True, text=True, check=True)
    entry.update(json.loads(score.stdout))
    truth, res = json.load(open(clip["truth"])), json.load(open(joints))
    entry.update(joint_analysis(truth, res))
    entry["frames"] = len(res["frames"])
    entry["fps_convert"] = round(entry["frames"] / max(entry["seconds"], 1e-3), 1)
    return entry


# ---------------------------------------------------------------------------------------------- report

def fmt(value, digits=2):
    return "–" if value is None else f"{value:.{digits}f}"


def ok(flag):
    return "met" if flag else "**not met**"


def scored(results, groups):
    return [r for r in results if r["group"] in groups and r.get("exit") == 0 and "err2d_mean_pct" in r]


def per_joint_worst(results, key="err2d_max_pct_every50_all16"):
    return {j: max(r[key][j] for r in results) for j in results[0][key]} if results else {}


def targets_section(results):
    syn = scored(results, ("synthetic", "sweep"))
    real = scored(results, ("pose2sim",))
    allr = syn + real
    failed = [r["clip"] for r in results if r.get("exit") != 0]
    rows = ["| target | scope | result | status |", "|---|---|---|---|"]

    def add(target, scope, clips, value_of, bound, show):
        if not clips:
            rows.append(f"| {target} | {scope} | no clip scored | **not met** |")
            return
        bad = [r for r in clips if not value_of(r) <= bound]
        worst = max(clips, key=value_of)
        detail = f"worst {show(worst)} ({worst['clip']}); {len(clips) - len(bad)}/{len(clips)} clips within"
        rows.append(f"| {target} | {scope} | {detail} | {ok(not bad)} |")

    add("first-frame worst joint ≤ 3.0 %", "synthetic + sweep", syn, lambda r: r["err2d_first_frame_max_pct"], 3.0,
        lambda r: f"{r['err2d_first_frame_max_pct']:.2f} %")
    add("2D mean ≤ 1.5 %", "all clips", allr, lambda r: r["err2d_mean_pct"], 1.5, lambda r: f"{r['err2d_mean_pct']:.2f} %")
    add("2D p95 ≤ 4 %", "all clips", allr, lambda r: r["err2d_p95_pct"], 4.0, lambda r: f"{r['err2d_p95_pct']:.2f} %")
    for scope, clips in (("synthetic + sweep", syn), ("Pose2Sim", real)):
        worst = per_joint_worst(clips, "err2d_max_pct_per_joint_every50") if clips else {}
        bad = [j for j, v in worst.items() if v > 4.57]
        detail = (f"worst joint {max(worst, key=worst.get)} {max(worst.values()):.2f} %; "
                  f"{len(worst) - len(bad)}/{len(worst)} joints within") if worst else "no clip scored"
        rows.append(f"| paper protocol ≤ 4.57 % per joint (max over clips) | {scope} | {detail} | {ok(worst and not bad)} |")
    add("PA-MPJPE ≤ 70 mm", "synthetic + sweep", syn, lambda r: r["pa_mpjpe_mm"], 70, lambda r: f"{r['pa_mpjpe_mm']:.1f} mm")
    add("PA-MPJPE ≤ 100 mm", "Pose2Sim", real, lambda r: r["pa_mpjpe_mm"], 100, lambda r: f"{r['pa_mpjpe_mm']:.1f} mm")
    beat = [r for r in allr if r["world_mpjpe_mm"] < r["flat_mpjpe_mm"]]
    rows.append(f"| MPJPE lower than flat z = 0 | all clips | {len(beat)}/{len(allr)} clips lower | "
                f"{ok(allr and len(beat) == len(allr))} |")
    if failed:
        rows.append(f"| every clip converts | all clips | failed: {', '.join(failed)} | **not met** |")
    return rows


def metrics_section(results):
    rows = ["| clip | group | setup | frames | first-frame worst 2D % | 2D mean % | 2D p95 % | paper protocol worst % | "
            "PCK@2% | MPJPE mm | flat z=0 MPJPE mm | PA-MPJPE mm | seconds | frames/s |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.get("exit") != 0:
            why = " ".join(r.get("stderr", [])).replace("|", "/")
            rows.append(f"| {r['clip']} | {r['group']} | {r['note']} | – | failed (exit {r.get('exit')}): {why} ||||||||||")
            continue
        rows.append(f"| {r['clip']} | {r['group']} | {r['note']} | {r['frames']} | {fmt(r['err2d_first_frame_max_pct'])} | "
                    f"{fmt(r['err2d_mean_pct'])} | {fmt(r['err2d_p95_pct'])} | {fmt(r['err2d_max_pct_every50'])} | "
                    f"{fmt(r['pck2pct'], 3)} | {fmt(r['mpjpe_mm'], 1)} | {fmt(r['flat_mpjpe_mm'], 1)} | "
                    f"{fmt(r['pa_mpjpe_mm'], 1)} | {fmt(r['seconds'], 1)} | {fmt(r['fps_convert'], 1)} |")
    return rows


def depth_section(results):
    rows = ["| clip | MPJPE of the joints file, mm | flat z = 0, mm | depth recovery buys, mm | score.py MPJPE (BVH), mm | lower than flat |",
            "|---|---|---|---|---|---|"]
    for r in scored(results, ("synthetic", "sweep", "pose2sim")):
        gain = r["flat_mpjpe_mm"] - r["world_mpjpe_mm"]
        rows.append(f"| {r['clip']} | {r['world_mpjpe_mm']:.1f} | {r['flat_mpjpe_mm']:.1f} | {gain:+.1f} "
                    f"({100 * gain / r['flat_mpjpe_mm']:+.0f} %) | {r['mpjpe_mm']:.1f} | {'yes' if gain > 0 else '**no**'} |")
    return rows


def paper_section(results):
    groups = (("synthetic + sweep", scored(results, ("synthetic", "sweep"))), ("Pose2Sim", scored(results, ("pose2sim",))))
    worst = {name: per_joint_worst(clips) for name, clips in groups}
    rows = ["| paper joint no. | paper max error % | our joint (assumed) | ours, synthetic + sweep % | within | "
            "ours, Pose2Sim % | within | if numbered from 1 instead: joint, synthetic % |",
            "|---|---|---|---|---|---|---|---|"]
    for number, paper in PAPER_TABLE1.items():
        joint = JOINTS[number]
        cells = []
        for name, _ in groups:
            v = worst[name].get(joint)
            cells += [fmt(v), "–" if v is None else ("yes" if v <= paper else "**no**")]
        alt = JOINTS[number - 1]
        alt_v = worst["synthetic + sweep"].get(alt)
        rows.append(f"| {number} | {paper:.2f} | {joint} | {' | '.join(cells)} | {alt} {fmt(alt_v)} |")
    return rows


def relative(path, markdown):
    return os.path.relpath(path, os.path.dirname(os.path.abspath(markdown)))


def generated_block(results, markdown, pictures, command, run_seconds):
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                           text=True).stdout.strip()
    converting = sum(r.get("seconds", 0) for r in results)
    reused = any(r.get("reused") for r in results)
    lines = [f"Regenerate with `{command}` from the repository root (builds nothing: build `vid2rig` first).",
             "",
             f"Generated {datetime.date.today().isoformat()} on {platform.machine()} Linux with {os.cpu_count()} cores "
             f"(shared with other jobs), vid2rig at {commit or 'unknown commit'}{' with uncommitted changes' if dirty else ''}. "
             f"Converting the {len(results)} clips took {converting / 60:.1f} min; "
             + (f"this report reused them (--reuse) and took {run_seconds / 60:.1f} min."
                if reused else f"the whole run, rendering and scoring included, {run_seconds / 60:.1f} min."),
             "", "### Targets", "", TARGETS_TEXT, ""] + targets_section(results) + [
             "", "### Per clip", "",
             "2D errors are percent of max(width, height) over the 14 tracked joints; *paper protocol* is the worst joint "
             "over frames 0, 50, 100, …; MPJPE is hip-centred (no rotation alignment, so a camera yaw the converter "
             "cannot know counts as error), PA-MPJPE after the best similarity transform per frame. "
             "Both come from the BVH as score.py reads it. *Flat* is the joints file's world positions with every z = 0, "
             "hip-centred the same way. Seconds are wall-clock for `vid2rig convert` (one clip at a time).", ""
             ] + metrics_section(results) + [
             "", "### What depth recovery buys", "",
             "Same hip-centred MPJPE from the joints file's world positions, as written and with z = 0.", ""
             ] + depth_section(results) + [
             "", "### Against the paper's Table 1", "",
             "The paper gives the worst error rate over 10 frames sampled every 50 for ten joints by number, without "
             "naming them. Assumption: its 16-joint model (figure 2) is numbered in our body-model order from 0 "
             "(0 abdomen, 1 chest, 2 neck, 3 head, 4-6 left shoulder/elbow/wrist, 7-9 right, 10-12 left hip/knee/ankle, "
             "13-15 right). The last column shows the other reading (numbered from 1). Ours is the maximum over the "
             "clips of each joint's worst every-50th-frame error; abdomen and chest are not tracked but derived, "
             "their 2D comes from the joints file. The paper's clip is its own 699-frame video with hand-marked truth; "
             "ours are the clips above.", ""] + paper_section(results)
    if pictures:
        lines += ["", "### Pictures", ""]
        for name, caption in PICTURES:
            path = os.path.join(pictures, name)
            if os.path.exists(path):
                lines += [f"**{caption}**", "", f"![{caption}]({relative(path, markdown)})", ""]
    return "\n".join(lines).rstrip() + "\n"


TEMPLATE = """# Accuracy

How close vid2rig's video conversion comes to known truth: rendered clips with exact joints and a real
multi-camera capture (Pose2Sim), scored with `../shared/tools/score.py`. Everything between the
`generated` markers is rewritten by `tests/bench/accuracy.py`; text outside them is kept.

<!-- generated:begin -->
<!-- generated:end -->
"""


def write_markdown(path, block):
    begin, end = "<!-- generated:begin -->", "<!-- generated:end -->"
    text = open(path).read() if os.path.exists(path) else TEMPLATE
    if begin not in text or end not in text:
        text = text.rstrip() + "\n\n" + begin + "\n" + end + "\n"
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write(head + begin + "\n" + block + end + tail)


# -------------------------------------------------------------------------------------------- pictures

PICTURES = [("per_joint_2d.png", "2D error per joint"), ("per_joint_3d.png", "3D error per joint (MPJPE, hip-centred)"),
            ("error_over_time.png", "Error over time"), ("skeleton_synthetic.png", "Truth and result, synthetic clip (dribble)"),
            ("skeleton_pose2sim.png", "Truth and result, Pose2Sim cam01")]


def draw_pictures(results, folder, snapshot_clips):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(folder, exist_ok=True)
    groups = [("shared synthetic", scored(results, ("synthetic",))), ("sweep", scored(results, ("sweep",))),
              ("Pose2Sim", scored(results, ("pose2sim",)))]
    groups = [(n, c) for n, c in groups if c]
    if not groups:
        return
    x = np.arange(len(TRACKED))
    width = 0.8 / len(groups)

    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for g, (name, clips) in enumerate(groups):
        mean = [np.mean([r["err2d_max_pct_per_joint_every50"][j] for r in clips]) for j in TRACKED]
        worst = [max(r["err2d_max_pct_per_joint_every50"][j] for r in clips) for j in TRACKED]
        axes[0].bar(x + (g - (len(groups) - 1) / 2) * width, worst, width, label=f"{name} ({len(clips)} clips)")
        axes[1].bar(x + (g - (len(groups) - 1) / 2) * width, mean, width, label=name)
    for number, paper in PAPER_TABLE1.items():
        if JOINTS[number] in TRACKED:
            k = TRACKED.index(JOINTS[number])
            axes[0].plot([k - 0.45, k + 0.45], [paper, paper], "k-", lw=2)
    axes[0].plot([], [], "k-", lw=2, label="paper Table 1 (joint no. = our index)")
    axes[0].axhline(4.57, color="r", ls="--", lw=1, label="target 4.57 %")
    axes[0].set_ylabel("worst every-50th-frame error, %")
    axes[0].set_title("2D error per joint: worst over clips (top), mean over clips (bottom), % of max(W, H)")
    axes[1].set_ylabel("mean over clips, %")
    axes[0].legend(fontsize=8)
    axes[1].set_xticks(x, TRACKED, rotation=40, ha="right")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "per_joint_2d.png"), dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(11, 4.5))
    for g, (name, clips) in enumerate(groups):
        mean = [np.mean([r["world_mpjpe_mm_per_joint"][j] for r in clips]) for j in TRACKED]
        flat = [np.mean([r["flat_mpjpe_mm_per_joint"][j] for r in clips]) for j in TRACKED]
        off = x + (g - (len(groups) - 1) / 2) * width
        bars = ax.bar(off, mean, width, label=f"{name}")
        ax.plot(off, flat, "_", color=bars.patches[0].get_facecolor(), markersize=14, mew=2.5)
    ax.plot([], [], "k_", markersize=14, mew=2.5, label="flat z = 0 (same group)")
    ax.set_xticks(x, TRACKED, rotation=40, ha="right")
    ax.set_ylabel("MPJPE, mm (mean over clips)")
    ax.set_title("3D error per joint, hip-centred, joints file world positions; dashes: the flat z = 0 baseline")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "per_joint_3d.png"), dpi=90)
    plt.close(fig)

    series = [r for r in scored(results, ("synthetic", "sweep", "pose2sim")) if r["clip"] in snapshot_clips]
    if series:
        fig, axes = plt.subplots(len(series), 2, figsize=(11, 3 * len(series)), squeeze=False)
        for row, r in zip(axes, series):
            row[0].plot(r["series_err2d_mean_pct"], label="mean over joints")
            row[0].plot(r["series_err2d_max_pct"], label="worst joint", alpha=0.7)
            row[0].axhline(1.5, color="g", ls=":", lw=1, label="1.5 % (mean target)")
            row[0].set_ylabel("2D error, %")
            row[0].set_title(f"{r['clip']}: 2D", fontsize=10)
            row[0].legend(fontsize=7)
            row[1].plot(r["series_mpjpe_mm"], label="recovered depth")
            row[1].plot(r["series_flat_mpjpe_mm"], label="flat z = 0", alpha=0.7)
            row[1].set_ylabel("MPJPE, mm")
            row[1].set_title(f"{r['clip']}: 3D (hip-centred)", fontsize=10)
            row[1].legend(fontsize=7)
        for a in axes[-1]:
            a.set_xlabel("frame")
        fig.tight_layout()
        fig.savefig(os.path.join(folder, "error_over_time.png"), dpi=90)
        plt.close(fig)

    for name, picture in ((snapshot_clips[0], "skeleton_synthetic.png"), (snapshot_clips[1], "skeleton_pose2sim.png")):
        r = next((r for r in scored(results, ("synthetic", "sweep", "pose2sim")) if r["clip"] == name), None)
        if r is not None:
            draw_skeletons(plt, r, os.path.join(folder, picture))


def draw_skeletons(plt, r, path, count=4):
    truth, res = json.load(open(r["truth"])), json.load(open(r["joints_file"]))
    rj = [res["joints"].index(j) for j in JOINTS]
    n = min(len(truth["frames"]), len(res["frames"]))
    frames = np.linspace(0, n - 1, count).round().astype(int)
    fig, axes = plt.subplots(2, count, figsize=(3 * count, 6.5), squeeze=False)
    for c, f in enumerate(frames):
        G = np.array(truth["frames"][f]["3d"], dtype=float)
        P = np.array(res["frames"][f]["world"], dtype=float)[rj]
        # Align on the tracked joints (as PA-MPJPE does), apply to all 16.
        Gt, Pt = G[TI], P[TI]
        mx, my = Pt.mean(0), Gt.mean(0)
        X0, Y0 = Pt - mx, Gt - my
        nx, ny = np.linalg.norm(X0), np.linalg.norm(Y0)
        U, S, Vt = np.linalg.svd(X0.T @ Y0 / (nx * ny))
        D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
        A = (S * np.diag(D)).sum() * ny / nx * (P - mx) @ (U @ D @ Vt) + my
        pa = 1000 * np.linalg.norm(A[TI] - Gt, axis=1).mean()
        for row, (axis, label) in enumerate(((0, "front (x, y)"), (2, "side (z, y)"))):
            ax = axes[row][c]
            for pts, colour, tag in ((G, "tab:green", "truth"), (A, "tab:red", "result")):
                for j, p in enumerate(PARENTS):
                    if p >= 0:
                        ax.plot([pts[j, axis], pts[p, axis]], [pts[j, 1], pts[p, 1]], "-", color=colour, lw=2,
                                label=tag if j == 1 else None)
                ax.plot(pts[:, axis], pts[:, 1], "o", color=colour, ms=3)
            ax.set_aspect("equal")
            ax.set_xlabel("x, m (subject's left →)" if axis == 0 else "z, m (forward →)", fontsize=8)
            ax.set_title(f"frame {f}, {label}" + (f"\nPA {pa:.0f} mm" if row == 0 else ""), fontsize=9)
            ax.tick_params(labelsize=7)
            if c == 0 and row == 0:
                ax.legend(fontsize=7)
    fig.suptitle(f"{r['clip']}: truth (green) and result after Procrustes (red)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


# ------------------------------------------------------------------------------------------------ main

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vid2rig", default=os.path.join(ROOT, "build", "converter", "vid2rig"))
    ap.add_argument("--shared", default=os.path.join(ROOT, "..", "shared"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "bench"))
    ap.add_argument("--clips", default="", help="comma-separated clip names (default: all)")
    ap.add_argument("--groups", default="synthetic,sweep,pose2sim")
    ap.add_argument("--reuse", action="store_true", help="keep conversions newer than the vid2rig binary")
    ap.add_argument("--markdown", default="")
    ap.add_argument("--pictures", default="", help="picture folder (default: accuracy/ beside the markdown)")
    args = ap.parse_args()
    args.vid2rig, args.shared, args.work = (os.path.abspath(p) for p in (args.vid2rig, args.shared, args.work))
    if not os.path.isdir(os.path.join(args.shared, "data")):
        print("SKIPPED: ../shared absent")
        return 0
    if not os.path.exists(args.vid2rig):
        print(f"{args.vid2rig}: no vid2rig binary (build it, or pass --vid2rig)", file=sys.stderr)
        return 2
    started = time.time()
    os.makedirs(args.work, exist_ok=True)
    wanted = set(filter(None, args.clips.split(",")))
    groups = set(filter(None, args.groups.split(",")))
    binary_time = os.path.getmtime(args.vid2rig)
    results = []
    for clip in clip_list(args.shared, args.work):
        if (wanted and clip["name"] not in wanted) or clip["group"] not in groups:
            continue
        entry = run_clip(clip, args, binary_time)
        print(json.dumps({k: v for k, v in entry.items() if not k.startswith("series_")}), flush=True)
        results.append(entry)
    json.dump(results, open(os.path.join(args.work, "accuracy.json"), "w"), indent=1)
    if args.markdown:
        pictures = args.pictures or os.path.join(os.path.dirname(os.path.abspath(args.markdown)), "accuracy")
        draw_pictures(results, pictures, ["dribble", "pose2sim-cam01"])
        command = "/usr/bin/python3 tests/bench/accuracy.py --vid2rig " + os.path.relpath(args.vid2rig, ROOT) + \
                  (" --work " + os.path.relpath(args.work, ROOT) if args.work != os.path.join(ROOT, "build", "bench") else "") + \
                  " --markdown " + os.path.relpath(os.path.abspath(args.markdown), ROOT)
        write_markdown(args.markdown, generated_block(results, args.markdown, pictures, command, time.time() - started))
    return 0


if __name__ == "__main__":
    sys.exit(main())

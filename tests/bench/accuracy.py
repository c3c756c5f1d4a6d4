#!/usr/bin/python3
"""Accuracy benchmark: converts the shared clips with vid2rig and scores them with shared/tools/score.py.

  tests/bench/accuracy.py [--vid2rig build/converter/vid2rig] [--shared ../shared] [--work build/bench]
                          [--clips dribble,jump,...] [--markdown FILE]

Synthetic clips run with --facing front and their NAME.background.png plate (walk-across has none:
its background is estimated from the video); Pose2Sim cam01 with --facing front and no plate, cam03
with --facing back and its plate, both --subject-height 1.72, against the triangulated .trc projected
into each camera (tests/bench/pose2sim_truth.py). Besides score.py's metrics it reports the same
hip-centred MPJPE with every depth set to 0 ("flat"), so the depth recovery must beat it, and the
conversion time. Prints a JSON line per clip and, with --markdown, writes the tables.
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def clips(shared):
    syn = os.path.join(shared, "data", "synthetic")
    out = []
    for name in ["dribble", "byebye", "jump", "walk-perspective", "walk-across"]:
        plate = os.path.join(syn, name + ".background.png")
        out.append({"name": name, "video": os.path.join(syn, name + ".mp4"), "truth": os.path.join(syn, name + ".truth.json"),
                    "args": ["--facing", "front"] + (["--background", plate] if os.path.exists(plate) else []),
                    "kind": "synthetic"})
    p2s = os.path.join(shared, "data", "video", "pose2sim-balancing")
    for cam, facing, plate in [("cam01", "front", None), ("cam03", "back", "cam03_background.png")]:
        out.append({"name": "pose2sim-" + cam, "video": os.path.join(p2s, cam + ".mp4"), "truth": None, "camera": cam,
                    "args": ["--facing", facing, "--subject-height", "1.72"] +
                            (["--background", os.path.join(p2s, plate)] if plate else []),
                    "kind": "real"})
    return out


def video_size(path):
    out = subprocess.run(["ffprobe", "-v", "error", "-select_streams", "v:0", "-show_entries", "stream=width,height",
                          "-of", "csv=p=0", path], capture_output=True, text=True, check=True).stdout
    w, h = out.strip().split(",")[:2]
    return int(w), int(h)


def flat_mpjpe_mm(truth_path, joints_path):
    """Hip-centred MPJPE of the joints file's world positions with z = 0 (what depth recovery must beat)."""
    sys.path.insert(0, os.path.join(SHARED, "tools"))
    from bvhfk import JOINTS
    truth = json.load(open(truth_path))
    res = json.load(open(joints_path))
    tracked = [j for j in JOINTS if j not in ("abdomen", "chest")]
    ti = [JOINTS.index(j) for j in tracked]
    ri = [res["joints"].index(j) for j in tracked]
    li, rh = tracked.index("left_hip"), tracked.index("right_hip")
    errors = []
    for f in range(min(len(truth["frames"]), len(res["frames"]))):
        G = np.array(truth["frames"][f]["3d"])[ti]
        P = np.array(res["frames"][f]["world"])[ri]
        P[:, 2] = 0
        G = G - 0.5 * (G[li] + G[rh])
        P = P - 0.5 * (P[li] + P[rh])
        errors.append(np.linalg.norm(G - P, axis=1))
    return round(1000 * float(np.mean(errors)), 1)


def main():
    global SHARED
    ap = argparse.ArgumentParser()
    ap.add_argument("--vid2rig", default="build/converter/vid2rig")
    ap.add_argument("--shared", default="../shared")
    ap.add_argument("--work", default="build/bench")
    ap.add_argument("--clips", default="")
    ap.add_argument("--markdown", default="")
    args = ap.parse_args()
    SHARED = args.shared
    if not os.path.isdir(os.path.join(SHARED, "data")):
        print("SKIPPED: ../shared absent")
        return 0
    os.makedirs(args.work, exist_ok=True)
    wanted = set(filter(None, args.clips.split(",")))
    results = []
    for clip in clips(SHARED):
        if wanted and clip["name"] not in wanted:
            continue
        base = os.path.join(args.work, clip["name"])
        truth = clip["truth"]
        if truth is None:
            p2s = os.path.dirname(clip["video"])
            w, h = video_size(clip["video"])
            truth = base + ".truth.json"
            subprocess.run([sys.executable, os.path.join(HERE, "pose2sim_truth.py"),
                            os.path.join(p2s, "S00_P00_T01_BalancingTrial_0-100.trc"), os.path.join(p2s, "Calib_qualisys.toml"),
                            "cam_" + clip["camera"][3:], str(w), str(h), truth], check=True)
        command = [args.vid2rig, "convert", clip["video"], "-o", base + ".bvh", "--joints", base + ".json"] + clip["args"]
        start = time.time()
        run = subprocess.run(command, capture_output=True, text=True)
        seconds = time.time() - start
        entry = {"clip": clip["name"], "kind": clip["kind"], "seconds": round(seconds, 1), "exit": run.returncode,
                 "stderr": run.stderr.strip().splitlines()[-3:]}
        if run.returncode == 0:
            score = subprocess.run([sys.executable, os.path.join(SHARED, "tools", "score.py"), truth, base + ".bvh",
                                    base + ".json"], capture_output=True, text=True, check=True)
            entry.update(json.loads(score.stdout))
            entry["flat_mpjpe_mm"] = flat_mpjpe_mm(truth, base + ".json")
        print(json.dumps(entry), flush=True)
        results.append(entry)
    json.dump(results, open(os.path.join(args.work, "accuracy.json"), "w"), indent=1)
    if args.markdown:
        write_markdown(results, args.markdown)
    return 0


def write_markdown(results, path):
    rows = ["| clip | first-frame worst 2D % | 2D mean % | 2D p95 % | paper protocol worst % | PCK@2% | MPJPE mm | flat z=0 MPJPE mm | PA-MPJPE mm | seconds |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r["exit"] != 0:
            rows.append(f"| {r['clip']} | failed (exit {r['exit']}): {' '.join(r['stderr'])} |||||||||")
            continue
        rows.append("| {clip} | {err2d_first_frame_max_pct} | {err2d_mean_pct} | {err2d_p95_pct} | {err2d_max_pct_every50} | "
                    "{pck2pct} | {mpjpe_mm} | {flat_mpjpe_mm} | {pa_mpjpe_mm} | {seconds} |".format(**r))
    text = "\n".join(rows) + "\n"
    with open(path, "w") as f:
        f.write(text)


if __name__ == "__main__":
    sys.exit(main())

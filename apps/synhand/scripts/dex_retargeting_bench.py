"""synhand's vector retargeting beside dex-retargeting's, on the same frames, in one run.

    pip install dex_retargeting torch      # torch: dex-retargeting imports it (CPU is enough)
    python apps/synhand/scripts/dex_retargeting_bench.py [--synhand target/release/synhand] [--json]

What it does, from the repository root:

1. ``synhand bench --keypoints-only --frames-out`` times synhand's keypoints figures and writes
   the 300 landmark frames they are timed on (the paradigmatic hand opening to a fist and back,
   seen through a camera, 30 Hz).
2. ``synhand map apps/synhand/configs/keypoints-allegro-vector.toml`` retargets those frames to
   Allegro (keypoints -> paradigmatic hand by IK -> vector retargeting).
3. dex-retargeting's ``VectorOptimizer`` (NLopt SLSQP on its Huber cost, with its defaults:
   huber_delta 0.02, norm_delta 4e-3) retargets the same frames onto the same Allegro URDF
   (``hand-plugins/urdf/models/allegro``, which comes from dex-urdf), with the same seven vectors
   (wrist to the four fingertips, thumb tip to the three others), the same rotation into the
   robot's frame and scale (fitted as synhand fits them: Kabsch over the palm-to-tip vectors of
   the first frame against the robot at its joints' midpoints, and the mean length ratio), the
   same low-pass filter (alpha = 1 - exp(-2 pi 10 Hz / 30 Hz)) and the same start (midpoints).
   Each ``SeqRetargeting.retarget`` call is timed.
4. Both answers are scored by one measure, computed here with pinocchio: the RMS over the seven
   vectors of ``|v_robot(q) - alpha R v_human|`` per frame.

The two costs differ (dex-retargeting: Huber on vector distances plus a step penalty, solved to
ftol 1e-6; synhand: squared distances with pinch weight 1, three damped Gauss-Newton steps per
frame), so the score shows what each buys with its time.
"""

import argparse
import importlib.metadata
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
URDF = os.path.join(ROOT, "hand-plugins/urdf/models/allegro/allegro_hand_right.urdf")
CONFIG = os.path.join(ROOT, "apps/synhand/configs/keypoints-allegro-vector.toml")
TIPS = ["link_15.0_tip", "link_3.0_tip", "link_7.0_tip", "link_11.0_tip"]  # thumb, index, middle, ring
HUMAN_TIPS = [4, 8, 12, 16]  # MediaPipe: thumb, index, middle, ring tips; 0 is the wrist
ORIGINS = ["base_link"] * 4 + [TIPS[0]] * 3
TASKS = TIPS + TIPS[1:]
HUMAN = np.array([[0, 0, 0, 0, 4, 4, 4], HUMAN_TIPS + HUMAN_TIPS[1:]])
RATE_HZ = 30.0
ALPHA = 1.0 - math.exp(-2.0 * math.pi * 10.0 / RATE_HZ)


def kabsch(a, b):
    """The rotation R minimising sum |R a_i - b_i|^2 (rows of a and b)."""
    h = a.T @ b
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--synhand", default=os.environ.get("SYNHAND_BIN", os.path.join(ROOT, "target/release/synhand")))
    ap.add_argument("--passes", type=int, default=3, help="passes over the 300 frames dex-retargeting is timed on")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    try:
        import torch  # noqa: F401  (dex-retargeting refuses to import without it)
        from dex_retargeting.optimizer import VectorOptimizer
        from dex_retargeting.optimizer_utils import LPFilter
        from dex_retargeting.robot_wrapper import RobotWrapper
        from dex_retargeting.seq_retarget import SeqRetargeting
    except ImportError as e:
        sys.exit(f"dex-retargeting is not installed ({e}); pip install dex_retargeting torch")

    tmp = tempfile.mkdtemp(prefix="synhand-dex-")
    frames_csv = os.path.join(tmp, "frames.csv")
    bench = subprocess.run(
        [a.synhand, "bench", "--keypoints-only", "--json", "--frames-out", frames_csv],
        check=True, capture_output=True, text=True, cwd=ROOT,
    )
    figures = {f["name"]: f for f in json.loads(bench.stdout)["figures"]}
    commands_csv = os.path.join(tmp, "synhand.csv")
    subprocess.run([a.synhand, "map", CONFIG, "--input", frames_csv, "-o", commands_csv],
                   check=True, capture_output=True, text=True, cwd=ROOT)

    frames = np.loadtxt(frames_csv, delimiter=",", skiprows=1)[:, 1:].reshape(-1, 21, 3)
    with open(commands_csv) as f:
        header = f.readline().strip().split(",")[2:]
    synhand_q = np.loadtxt(commands_csv, delimiter=",", skiprows=1)[:, 2:]

    robot = RobotWrapper(URDF)
    names = robot.dof_joint_names
    order = [header.index(n) for n in names]  # synhand's columns in pinocchio's order
    synhand_q = synhand_q[:, order]
    tip_ids = [robot.get_link_index(n) for n in ["base_link"] + TIPS]

    def robot_vectors(q):
        robot.compute_forward_kinematics(q)
        p = {n: robot.get_link_pose(i)[:3, 3] for n, i in zip(["base_link"] + TIPS, tip_ids)}
        return np.array([p[t] - p[o] for o, t in zip(ORIGINS, TASKS)])

    def human_vectors(lm):
        return lm[HUMAN[1]] - lm[HUMAN[0]]

    mid = robot.joint_limits.mean(1)
    r0, h0 = robot_vectors(mid), human_vectors(frames[0])
    rot = kabsch(h0[:4], r0[:4])
    scale = np.linalg.norm(r0[:4], axis=1).mean() / np.linalg.norm(h0[:4], axis=1).mean()

    def make():
        opt = VectorOptimizer(robot, names, ORIGINS, TASKS, HUMAN, scaling=scale)
        return SeqRetargeting(opt, has_joint_limits=True, lp_filter=LPFilter(ALPHA))

    ret = make()
    dex_q, times = [], []
    for p in range(a.passes):
        for k, lm in enumerate(frames):
            ref = (rot @ human_vectors(lm).T).T
            t0 = time.perf_counter()
            q = ret.retarget(ref)
            times.append(time.perf_counter() - t0)
            if p == 0:
                dex_q.append(q)
    dex_q = np.array(dex_q)

    def score(qs):
        e = []
        for q, lm in zip(qs, frames):
            target = scale * (rot @ human_vectors(lm).T).T
            e.append(math.sqrt(np.mean(np.sum((robot_vectors(q) - target) ** 2, axis=1))))
        return np.array(e)

    s_syn, s_dex = score(synhand_q), score(dex_q)
    t = np.array(times) * 1e6
    syn_map = figures["vector retargeting -> Allegro (4 pairs, 7 vectors, 3 Gauss-Newton steps), one frame"]
    syn_step = figures["pipeline step: keypoints -> paradigmatic (IK) -> vector retargeting -> Allegro"]
    report = {
        "frames": len(frames),
        "dex_retargeting": {
            "version": importlib.metadata.version("dex_retargeting"),
            "torch": f"{torch.__version__}, {torch.get_num_threads()} threads",
            "retarget_us_median": float(np.median(t)),
            "retarget_us_p90": float(np.percentile(t, 90)),
            "retarget_us_min": float(t.min()),
            "vector_rms_mm_median": float(np.median(s_dex) * 1e3),
            "vector_rms_mm_p90": float(np.percentile(s_dex, 90) * 1e3),
        },
        "synhand": {
            "vector_retargeting_us_median": syn_map["median_ns"] * 1e-3,
            "vector_retargeting_us_min": syn_map["min_ns"] * 1e-3,
            "whole_step_with_ik_us_median": syn_step["median_ns"] * 1e-3,
            "vector_rms_mm_median": float(np.median(s_syn) * 1e3),
            "vector_rms_mm_p90": float(np.percentile(s_syn, 90) * 1e3),
        },
        "joint_difference_rad_rms": float(np.sqrt(np.mean((synhand_q - dex_q) ** 2))),
        "scale": float(scale),
    }
    if a.json:
        print(json.dumps(report, indent=2))
        return
    d, s = report["dex_retargeting"], report["synhand"]
    print(f"{len(frames)} frames, Allegro, 7 vectors, scale {scale:.3f}")
    print(f"  dex-retargeting {d['version']} (torch {d['torch']}): retarget {d['retarget_us_median']:.0f} us median "
          f"({d['retarget_us_p90']:.0f} p90, {d['retarget_us_min']:.0f} min); vector RMS "
          f"{d['vector_rms_mm_median']:.2f} mm median, {d['vector_rms_mm_p90']:.2f} mm p90")
    print(f"  synhand: vector retargeting {s['vector_retargeting_us_median']:.1f} us median "
          f"(whole step with the IK {s['whole_step_with_ik_us_median']:.1f} us); vector RMS "
          f"{s['vector_rms_mm_median']:.2f} mm median, {s['vector_rms_mm_p90']:.2f} mm p90")
    print(f"  joints differ by {report['joint_difference_rad_rms']:.3f} rad RMS")


if __name__ == "__main__":
    main()

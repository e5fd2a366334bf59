"""Derive ``exo_pin/data/gait/stance_normative.csv`` from OpenSim's example walking trial (run once; the package
and its tests read only the CSV).

    python benchmarks/build_stance_normative.py [FOLDER] [--out CSV]

FOLDER holds OpenSim's example trial (default ``../shared/gait/opensim``): gait10dof18musc subject01's walk
(opensim-models, ``subject01_walk_grf.mot`` with ``subject01_walk_grf.xml``, ``subject01_walk_IK.mot``, the
scaled model ``subject01.osim``; 72.6 kg, 1.80 m). The right foot's stance is the trial's samples with the
vertical ground reaction above 20 N (:data:`exo_pin.stance.moments.STANCE_THRESHOLD_N`) between its heel strike
at 0.618 s and its toe-off at 1.41 s; each curve is resampled linearly at 0, 1, ..., 100 % of that stance.

* Forces: the ground reaction on the right foot in the leg's world axes (x forward, y left = medial for the right
  foot, z up), over body weight (72.6 kg times 9.81 m/s^2).
* Centre of pressure: in the exo leg's sole frame (``heel``: at the heel, on the sole, x heel to toe), the foot
  placed by the trial's own pelvis motion and joint angles on the subject's leg with the scaled model's segment
  lengths (as ``benchmarks/stance_opensim.py``), lowered so that its sole meets the COP's height at foot flat
  (20-60 % of stance: the planar model's ankle height differs from the exo's by a few cm). ``cop_along``: the
  distance from the heel over the foot's length (0.2736 m), clipped to 0-1 (under 20-50 N at the two ends the
  COP wanders a few cm beyond the foot). ``cop_across``: toward +y (medial), over the foot's length, less its
  vertical-force-weighted mean (the planar model has no hip adduction: the foot's lateral placement is not
  resolved, its excursion is).
* ``free_moment_z``: the vertical free moment at the COP (the file's ``ground_torque_y``), over body weight times
  the foot's length.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

import exo_pin
from exo_pin.leg.anthropometry import with_lengths
from exo_pin.motion.osim import segment_lengths
from exo_pin.stance.moments import STANCE_THRESHOLD_N, trial_load

MASS_KG, HEIGHT_M, G = 72.6, 1.80, 9.81
WINDOW_S = (0.5, 1.5)
"""The right stance of the trial (0.618-1.41 s) is the one loaded stretch inside this window."""
FOOT_FLAT = (0.20, 0.60)
HEADER = """\
# Normative stance of the right foot, 0-100 % of stance (heel strike to toe-off), derived by
# benchmarks/build_stance_normative.py from OpenSim's example walking trial: opensim-models,
# Pipelines/Gait10dof18musc, subject01_walk_grf.mot / subject01_walk_IK.mot / subject01.osim
# (gait10dof18musc, subject01 walk, 72.6 kg; https://github.com/opensim-org/opensim-models;
# the repository states no licence file at its root: cited as its README asks).
# Right stance 0.6183-1.4083 s (vertical force > 20 N). Forces over body weight in the leg's world axes
# (x forward, y medial for the right foot, z up); cop_along heel (0) to toe (1) and cop_across (medial +, less its
# force-weighted mean) over the foot length; free_moment_z over body weight x foot length. exo_pin/data/gait/README.md.
"""


def subject_leg(folder: Path, tmp: Path):
    """The trial's subject with the scaled model's thigh, shank and ankle height (``winter`` set otherwise)."""
    subject = exo_pin.Subject(height_m=HEIGHT_M, mass_kg=MASS_KG)
    seg = segment_lengths(folder / "subject01.osim")
    coefficients = with_lengths("winter", HEIGHT_M, tmp / "lengths.yaml",
                                {"thigh": seg.thigh_m, "shank": seg.shank_m, "ankle_height": seg.ankle_height_m},
                                "subject01.osim")
    return exo_pin.load_subject(subject, coefficients, geometry=False, friction=None)


def sole_frames(robot, load, traj, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sole frame (``heel``) in the world at ``ts``: rotations (n, 3, 3) and origins (n, 3)."""
    pelvis = load.pelvis_at(ts)
    q = np.column_stack([np.interp(ts, traj.t, traj.q[:, j]) for j in range(traj.q.shape[1])])
    model = robot.model
    data = model.createData()
    heel = model.getFrameId("heel")
    R, p = np.empty((ts.size, 3, 3)), np.empty((ts.size, 3))
    for k in range(ts.size):
        pin.framesForwardKinematics(model, data, q[k])
        H = data.oMf[heel]
        R[k] = pelvis.rotation[k] @ H.rotation
        p[k] = pelvis.position[k] + pelvis.rotation[k] @ H.translation
    return R, p


def derive(folder: Path) -> tuple[np.ndarray, dict]:
    """The 101-row table and what it came from."""
    with tempfile.TemporaryDirectory() as tmp:
        robot = subject_leg(folder, Path(tmp))
    traj, load, _ = trial_load(robot, folder / "subject01_walk_IK.mot", folder / "subject01_walk_grf.xml",
                               hip=folder / "subject01.osim")
    t, force, point, moment = load.t, load.force, load.point, load.moment
    inside = (t > WINDOW_S[0]) & (t < WINDOW_S[1]) & (force[:, 2] > STANCE_THRESHOLD_N)
    idx = np.flatnonzero(inside)
    if not np.all(np.diff(idx) == 1):
        raise RuntimeError("the right stance is not one loaded stretch inside the window")
    ts = t[idx]
    u = (ts - ts[0]) / (ts[-1] - ts[0])
    model = robot.model
    foot_m = float(np.linalg.norm(model.frames[model.getFrameId("toe")].placement.translation
                                  - model.frames[model.getFrameId("heel")].placement.translation))
    R, p = sole_frames(robot, load, traj, ts)
    local = np.einsum("kji,kj->ki", R, point[idx] - p)  # R^T (cop - origin)
    flat = (u >= FOOT_FLAT[0]) & (u <= FOOT_FLAT[1])
    drop = float(np.median(local[flat, 2]))  # the COP below the sole at foot flat: lower the foot by it
    local = np.einsum("kji,kj->ki", R, point[idx] - p - np.array([0.0, 0.0, drop]))
    bw = MASS_KG * G
    fz = force[idx, 2]
    across = local[:, 1] - np.sum(local[:, 1] * fz) / np.sum(fz)
    pct = np.linspace(0.0, 100.0, 101)
    cols = {"force_x_bw": force[idx, 0] / bw, "force_y_bw": force[idx, 1] / bw, "force_z_bw": fz / bw,
            "cop_along": np.clip(local[:, 0] / foot_m, 0.0, 1.0), "cop_across": across / foot_m,
            "free_moment_z": moment[idx, 2] / (bw * foot_m)}
    table = np.column_stack([pct] + [np.interp(pct / 100.0, u, c) for c in cols.values()])
    about = {"stance_s": (float(ts[0]), float(ts[-1])), "foot_m": foot_m, "sole_drop_m": drop,
             "columns": ["stance_pct", *cols]}
    return table, about


def write(table: np.ndarray, columns: list[str], out: Path) -> None:
    """The CSV, its header comment first."""
    lines = [HEADER.rstrip("\n"), ",".join(columns)]
    lines += [",".join([f"{row[0]:g}"] + [f"{x:.5f}" for x in row[1:]]) for row in table]
    out.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = Path(__file__).resolve().parents[1]
    ap.add_argument("folder", nargs="?", default=str(root.parent / "shared/gait/opensim"))
    ap.add_argument("--out", default=str(root / "exo_pin/data/gait/stance_normative.csv"))
    args = ap.parse_args(argv)
    table, about = derive(Path(args.folder))
    write(table, about["columns"], Path(args.out))
    fz = table[:, 3]
    first, second = fz[:50].max(), fz[50:].max()
    valley = fz[int(np.argmax(fz[:50])):50 + int(np.argmax(fz[50:]))].min()
    print(f"stance {about['stance_s'][0]:.4f}-{about['stance_s'][1]:.4f} s, foot {about['foot_m']:.4f} m, sole lowered "
          f"{-100 * about['sole_drop_m']:.1f} cm; vertical peaks {first:.3f} and {second:.3f} BW, valley {valley:.3f} BW; "
          f"fore-aft {table[:, 1].min():.3f} to {table[:, 1].max():.3f} BW; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

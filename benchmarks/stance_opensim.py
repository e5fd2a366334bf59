"""The stance leg on OpenSim's walking example against OpenSim's own inverse dynamics (issue 35, in progress).

    python benchmarks/stance_opensim.py [FOLDER] [--coefficients SET]

FOLDER holds OpenSim's gait10dof18musc walking trial (``subject01_walk_IK.mot``, ``subject01_walk_grf.xml`` with
its ``.mot``, ``subject01_walk_ID.sto``; default ``../shared/gait/opensim``). Over stance (vertical ground
reaction above 20 N), per sagittal joint, the RMS difference of exo_pin's joint torque from OpenSim's moment in
% of OpenSim's stance peak, and the correlation, for four loads: none (the hanging leg); the ground reaction with
the pelvis upright and still at the hip centre; with the pelvis at its measured pose but still (gravity and the
load in its axes); and on the pelvis's measured motion (a free-flyer root: its accelerations too).
The subject is the example's (72.6 kg, 1.80 m); its hip centre in the pelvis is the model's (subject01.osim).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import exo_pin
from exo_pin.leg.loads import BaseMotion, MovingBase, Wrench, loaded_inverse_dynamics
from exo_pin.motion.grf import OPENSIM_TO_LEG, read_ground_reaction
from exo_pin.motion.labfiles import storage_table
from exo_pin.motion.pelvis import pelvis_from_storage
from exo_pin.motion.spec import reference_from_spec
from exo_pin.stance.moments import trial_moments

HIP_OFFSET = np.array([-0.0724378, -0.0677247, 0.0855524])  # subject01.osim: hip_r's pelvis_offset translation
JOINTS = {"hip_flexion": (1, "hip_flexion_r_moment", 1.0), "knee_flexion": (3, "knee_angle_r_moment", -1.0),
          "ankle_dorsiflexion": (5, "ankle_angle_r_moment", 1.0)}  # exo index, OpenSim column, sign (as the angles')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared/gait/opensim"))
    ap.add_argument("--coefficients", default="winter")
    args = ap.parse_args(argv)
    d = Path(args.folder)
    ik, grf_file, ref_file = d / "subject01_walk_IK.mot", d / "subject01_walk_grf.xml", d / "subject01_walk_ID.sto"
    ref = storage_table(ref_file)
    rate = round(1.0 / np.median(np.diff(ref.t)))
    subject = exo_pin.Subject(height_m=1.80, mass_kg=72.6)
    robot = exo_pin.load_subject(subject, args.coefficients, geometry=False, friction=None)
    traj = reference_from_spec(str(ik), rate_hz=rate, subject=subject, check_limits=False)
    t = traj.t
    grf = read_ground_reaction(grf_file)
    pelvis = pelvis_from_storage(ik, HIP_OFFSET)
    F, P, M = (np.column_stack([np.interp(t, grf.t, x[:, j]) for j in range(3)]) for x in (grf.force, grf.point, grf.torque))
    hip = np.column_stack([np.interp(t, pelvis.t, (pelvis.position @ OPENSIM_TO_LEG)[:, j]) for j in range(3)])
    ks = [int(np.argmin(np.abs(pelvis.t - x))) for x in t]
    model, data, base = robot.model, robot.create_data(), MovingBase(robot)
    T = OPENSIM_TO_LEG
    out = {"none": [], "ground, pelvis upright and still": [], "ground, pelvis at its pose, still": [],
           "ground, pelvis moving": [], "trial_moments (the library)": []}
    for k in range(t.size):
        q, v, a = traj.q[k], traj.qd[k], traj.qdd[k]
        out["none"].append(loaded_inverse_dynamics(model, data, q, v, a))
        w_fixed = Wrench("foot", T @ F[k], T @ (P[k] - hip[k]), T @ M[k])
        out["ground, pelvis upright and still"].append(loaded_inverse_dynamics(model, data, q, v, a, [w_fixed]))
        ground = [Wrench("foot", T @ F[k], T @ P[k], T @ M[k])]
        now = pelvis.at(ks[k])
        still = BaseMotion(now.rotation, now.position)
        out["ground, pelvis at its pose, still"].append(base.inverse_dynamics(still, q, v, a, ground))
        out["ground, pelvis moving"].append(base.inverse_dynamics(now, q, v, a, ground))
    out["trial_moments (the library)"] = trial_moments(robot, ik, grf_file, d / "subject01.osim").tau
    stance = F[:, 1] > 20.0
    print(f"OpenSim gait10dof18musc walking, {stance.sum()} stance samples of {t.size}, coefficients "
          f"{args.coefficients}: stance RMS difference, % of OpenSim's stance peak (correlation)")
    print("| load | " + " | ".join(JOINTS) + " |\n|---|" + "---|" * len(JOINTS))
    for name, taus in out.items():
        taus = np.array(taus)
        cells = []
        for _joint, (i, col, sign) in JOINTS.items():
            theirs = sign * np.interp(t, ref.t, ref.read(col))
            ours = taus[:, i]
            rms = np.sqrt(np.mean((ours[stance] - theirs[stance]) ** 2)) / np.abs(theirs[stance]).max()
            r = np.corrcoef(ours[stance], theirs[stance])[0, 1]
            cells.append(f"{100 * rms:.1f} ({r:.3f})")
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

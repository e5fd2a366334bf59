"""The stance leg on OpenSim's walking example against OpenSim's own inverse dynamics (issue 35, in progress).

    python benchmarks/stance_opensim.py [FOLDER] [--coefficients SET]

FOLDER holds OpenSim's gait10dof18musc walking trial (``subject01_walk_IK.mot``, ``subject01_walk_grf.xml`` with
its ``.mot``, ``subject01_walk_ID.sto``; default ``../shared/gait/opensim``). Over stance (vertical ground
reaction above 20 N), per sagittal joint, the RMS difference of exo_pin's joint torque from OpenSim's moment in
% of OpenSim's stance peak, and the correlation, for four loads: none (the hanging leg); the ground reaction with
the pelvis upright and still at the hip centre; with the pelvis at its measured pose but still (gravity and the
load in its axes); and on the pelvis's measured motion (a free-flyer root: its accelerations too).
The subject is the example's (72.6 kg, 1.80 m); its hip centre in the pelvis is the model's (subject01.osim);
the last two rows are the library's :func:`exo_pin.stance.moments.trial_moments`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import exo_pin
from exo_pin.leg.loads import Wrench, loaded_inverse_dynamics
from exo_pin.motion.grf import OPENSIM_TO_LEG, read_ground_reaction
from exo_pin.motion.labfiles import storage_table
from exo_pin.motion.osim import hip_offset
from exo_pin.motion.pelvis import pelvis_from_storage
from exo_pin.stance.moments import trial_moments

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
    robot = exo_pin.load_subject(exo_pin.Subject(height_m=1.80, mass_kg=72.6), args.coefficients, geometry=False,
                                 friction=None)
    osim = d / "subject01.osim"  # the hip centre in the pelvis, from the lab's scaled model
    moving = trial_moments(robot, ik, grf_file, osim)
    still = trial_moments(robot, ik, grf_file, osim, pelvis_moving=False)
    t = moving.t
    grf = read_ground_reaction(grf_file)
    hip = pelvis_from_storage(ik, hip_offset(osim), at=t).position
    T = OPENSIM_TO_LEG
    F, P, M = (np.column_stack([np.interp(t, grf.t, x[:, j]) for j in range(3)]) @ T.T
               for x in (grf.force, grf.point, grf.torque))
    model, data = robot.model, robot.create_data()
    motion = list(zip(moving.q, moving.qd, moving.qdd))
    out = {"none": [loaded_inverse_dynamics(model, data, q, v, a) for q, v, a in motion],
           "ground, pelvis upright and still": [
               loaded_inverse_dynamics(model, data, q, v, a, [Wrench("foot", F[k], P[k] - hip[k], M[k])])
               for k, (q, v, a) in enumerate(motion)],
           "ground, pelvis at its pose, still": still.tau,
           "ground, pelvis moving": moving.tau}
    stance = moving.stance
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

"""The stance leg on OpenSim's example trials against OpenSim's own inverse dynamics (issue 35).

    python benchmarks/stance_opensim.py [FOLDER] [--trial walking|running|both] [--coefficients SET]

FOLDER holds OpenSim's example trials (default ``../shared/gait/opensim``): gait10dof18musc walking
(``subject01_walk_IK.mot``, ``subject01_walk_grf.xml`` with its ``.mot``, OpenSim's result
``subject01_walk_ID.sto``, the model ``subject01.osim``) and Hamner's running (``subject02_running_ik.mot``,
``External_Loads.xml`` with ``subject02_running_grf.mot``, ``subject02_scaled.osim``; OpenSim's
``InverseDynamicsTool`` is run on it here, 6 Hz coordinate low-pass and muscles excluded as in the walking
setup, which needs the ``opensim`` package of the test extra). Over stance (vertical ground reaction above 20 N),
per joint, the RMS difference of exo_pin's joint torque (:func:`exo_pin.stance.moments.trial_moments`, its
defaults: 6 Hz low-pass, pelvis moving) from OpenSim's moment in % of OpenSim's stance peak, and the correlation,
for three loads: none (the hanging leg), the ground reaction with the pelvis at its measured pose but still,
and on the pelvis's measured motion (a free-flyer root); the last two with the coefficient set's segment lengths
and with the scaled model's (:func:`exo_pin.motion.osim.segment_lengths`, its masses and inertias still the set's).
Subjects: walking, 72.6 kg (the model's mass) and 1.80 m (the example's); running, the model's 65.9 kg and
1.83 m, the walking subject's height scaled by the two models' hip-to-heel lengths (0.942 / 0.926 m).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

import exo_pin
from exo_pin.leg.anthropometry import with_lengths
from exo_pin.leg.loads import loaded_inverse_dynamics
from exo_pin.motion.labfiles import storage_table
from exo_pin.motion.osim import segment_lengths
from exo_pin.stance.moments import trial_moments

JOINTS = {"hip_flexion": (1, "hip_flexion_r_moment", 1.0), "hip_adduction": (0, "hip_adduction_r_moment", 1.0),
          "knee_flexion": (3, "knee_angle_r_moment", -1.0), "ankle_dorsiflexion": (5, "ankle_angle_r_moment", 1.0)}
"""exo index, OpenSim column, sign (the angles' mapping, exo_pin.motion.mappings)."""
TRIALS = {"walking": {"ik": "subject01_walk_IK.mot", "grf": "subject01_walk_grf.xml", "model": "subject01.osim",
                      "reference": "subject01_walk_ID.sto", "height_m": 1.80, "mass_kg": 72.6},
          "running": {"ik": "subject02_running_ik.mot", "grf": "External_Loads.xml", "model": "subject02_scaled.osim",
                      "reference": None, "height_m": 1.80 * 0.9423 / 0.9259, "mass_kg": 65.9}}


def opensim_moments(folder: Path, trial: dict, out: Path) -> Path:
    """Run OpenSim's InverseDynamicsTool on a trial (6 Hz, muscles excluded); its ``.sto``."""
    import opensim as osim

    osim.Logger.setLevelString("error")  # its tool logs every step
    osim.Logger.removeFileSink()
    table = storage_table(folder / trial["ik"])
    model = osim.Model(str(folder / trial["model"]))  # held: the tool keeps a pointer to it
    tool = osim.InverseDynamicsTool()
    tool.setModel(model)
    tool.setCoordinatesFileName(str(folder / trial["ik"]))
    tool.setExternalLoadsFileName(str(folder / trial["grf"]))
    tool.setLowpassCutoffFrequency(6.0)
    tool.setStartTime(float(table.t[0]))
    tool.setEndTime(float(table.t[-1]))
    excluded = osim.ArrayStr()
    excluded.append("Muscles")
    tool.setExcludedForces(excluded)
    tool.setResultsDir(str(out))
    tool.setOutputGenForceFileName("opensim_ID.sto")
    if not tool.run():
        raise RuntimeError("OpenSim's InverseDynamicsTool failed")
    return out / "opensim_ID.sto"


def _leg(trial: dict, coefficients: str, folder: Path, tmp: Path, lengths: bool):
    """The trial's subject on ``coefficients``, or on them with the scaled model's segment lengths."""
    subject = exo_pin.Subject(height_m=trial["height_m"], mass_kg=trial["mass_kg"])
    if lengths:
        seg = segment_lengths(folder / trial["model"])
        coefficients = with_lengths(coefficients, subject.height_m, tmp / "lengths.yaml",
                                    {"thigh": seg.thigh_m, "shank": seg.shank_m, "ankle_height": seg.ankle_height_m},
                                    trial["model"])
    return exo_pin.load_subject(subject, coefficients, geometry=False, friction=None, armature=0.0)  # as OpenSim's


def compare(name: str, folder: Path, coefficients: str) -> None:
    trial = TRIALS[name]
    files = [folder / trial[k] for k in ("ik", "grf", "model")]
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        ref_file = folder / trial["reference"] if trial["reference"] else opensim_moments(folder, trial, Path(tmp))
        ref = storage_table(ref_file)
        for lengths in (False, True):
            robot = _leg(trial, coefficients, folder, Path(tmp), lengths)
            tag = "the model's segment lengths" if lengths else f"{coefficients}'s segment lengths"
            moving = trial_moments(robot, *files)
            if not lengths:
                model, data = robot.model, robot.create_data()
                runs["none"] = np.array([loaded_inverse_dynamics(model, data, q, v, a)
                                         for q, v, a in zip(moving.q, moving.qd, moving.qdd)])
            runs[f"ground, pelvis at its pose, still; {tag}"] = trial_moments(robot, *files, pelvis_moving=False).tau
            runs[f"ground, pelvis moving; {tag}"] = moving.tau
    t, stance = moving.t, moving.stance
    joints = {j: v for j, v in JOINTS.items() if v[1] in ref.columns}
    print(f"\n{name}: {stance.sum()} stance samples of {t.size}, {trial['mass_kg']:g} kg, {trial['height_m']:.2f} m; "
          f"OpenSim from {ref_file.name if trial['reference'] else 'its tool, run here'}"
          "\nstance RMS difference, % of OpenSim's stance peak (correlation)")
    print("| load | " + " | ".join(joints) + " |\n|---|" + "---|" * len(joints))
    peaks = []
    for label, taus in runs.items():
        cells = []
        for joint, (i, col, sign) in joints.items():
            theirs = sign * np.interp(t, ref.t, ref.read(col))
            ours = taus[:, i]
            rms = np.sqrt(np.mean((ours[stance] - theirs[stance]) ** 2)) / np.abs(theirs[stance]).max()
            r = np.corrcoef(ours[stance], theirs[stance])[0, 1]
            cells.append(f"{100 * rms:.1f} ({r:.3f})")
            if label == "none":
                peaks.append(f"{joint} {np.abs(theirs[stance]).max():.0f}")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print("OpenSim's stance peaks, N m: " + ", ".join(peaks))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default=str(Path(__file__).resolve().parents[2] / "shared/gait/opensim"))
    ap.add_argument("--trial", choices=(*TRIALS, "both"), default="both")
    ap.add_argument("--coefficients", default="winter")
    args = ap.parse_args(argv)
    for name in TRIALS if args.trial == "both" else (args.trial,):
        compare(name, Path(args.folder), args.coefficients)
    return 0


if __name__ == "__main__":
    sys.exit(main())

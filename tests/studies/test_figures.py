"""The comparison's figures (exo_pin.studies.figures): one file per figure, the paper's figure numbers
on the paper's movements and none on walking, each controller's torques once, and nothing drawn for a
controller or an estimate the runs do not have."""

from __future__ import annotations

from exo_pin.controllers import make_controller
from exo_pin.leg.model import load_subject
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.studies.figures import comparison_figures
from exo_pin.studies.robustness import movement_trajectories


def test_each_figure_is_one_file_named_as_the_paper_numbers_it(tmp_path):
    robot = load_subject(geometry=False)
    full = movement_trajectories("simultaneous", robot.subject)["simultaneous"]
    trajs = {"simultaneous": Trajectory(full.t[:200], full.q[:200], full.qd[:200], full.qdd[:200], full.name),
             **movement_trajectories("walking_fast", robot.subject, walking_seconds=0.2)}
    results = {mode: {name: simulate(make_controller(name, robot), Plant(robot), traj) for name in ("ctc", "pd")}
               for mode, traj in trajs.items()}
    names = comparison_figures(results, tmp_path)
    assert names == ["fig22_tracking_simultaneous.png", "errors_all_simultaneous.png",
                     "tracking_walking_fast.png", "errors_all_walking_fast.png",
                     "fig24_torques_ctc.png", "torques_pd.png"]
    for name in names:
        assert (tmp_path / name).stat().st_size > 10_000, name
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)  # no hybrid, no velocity estimate

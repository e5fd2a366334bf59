"""Walking: real normative gait for a subject, the hybrid with each shipped network against PD + gravity.

    python examples/walking.py      # prints the table, writes walking_run/ and walking_run/replay.html
"""

import exo_pin
from exo_pin.controllers import make_controller
from exo_pin.motion.walking import leg_length_m, normative_motion, walking_motion
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.studies.view import replay

subject = exo_pin.Subject.from_imperial(height_in=65, weight_lb=195)   # not a Table 2 grid point
robot = exo_pin.load_subject(subject)
leg = leg_length_m(subject.height_m)
motions = {
    "slow class": walking_motion("slow", 4.0, leg_m=leg),      # the mean curves of the real data
    "1.3 m/s": walking_motion(1.3, 4.0, leg_m=leg),            # between the two classes
    "normative seed 7": normative_motion(7, 4.0, leg_m=leg),   # a member of the varied family
}
runs = {"hybrid (paper)": ("hybrid", "paper"), "hybrid (wide)": ("hybrid", "wide"), "pd_gravity": ("pd_gravity", None)}
print(f"{'motion':18s} {'controller':15s} {'worst max |e| deg':>18s} {'PD share hip/knee flexion':>26s}")
for label, motion in motions.items():
    for name, (ctl, net) in runs.items():
        options = {"net": exo_pin.networks.resolve(net)} if net else {}  # a shipped network, loaded once
        result = simulate(make_controller(ctl, robot, **options), Plant(robot), motion)
        m = result.metrics()
        share = m.get("feedback_rms_share")
        split = f"{share[1]:.2f} / {share[3]:.2f}" if share else ""
        print(f"{label:18s} {name:15s} {max(m['max_abs_error_deg']):18.3f} {split:>26s}")
        if label == "slow class" and name == "hybrid (wide)":
            result.write("walking_run")
            replay(robot, result.t, result.q, result.q_ref, html="walking_run/replay.html")
print("open walking_run/replay.html in a browser (self-contained, works offline)")

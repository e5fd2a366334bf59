"""The tour, part two: run the paper's hybrid controller on a subject and look at it in meshcat.

    python examples/tour_control.py      # writes hybrid_run/ and hybrid_run/replay.html
"""

import exo_pin
from exo_pin.controllers import make_controller
from exo_pin.motion.movements import paper_motion
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.studies.view import replay

robot = exo_pin.load_subject(exo_pin.Subject.from_imperial(height_in=66, weight_lb=185))
motion = paper_motion("simultaneous", 100.0)          # Fig 10's movement at 100 deg/s

net = exo_pin.networks.resolve()                      # the default shipped network (lagrangian), loaded once
controller = make_controller("hybrid", robot, net=net)  # network + PD (Kp 3000, Kv 250)
result = simulate(controller, Plant(robot), motion)   # the continuous-time loop (implicit scheme), 1 kHz
m = result.metrics()
print("max |error| per joint, deg:", [round(x, 4) for x in m["max_abs_error_deg"]])
print(f"controller time per tick: {m['mean_tick_us']:.1f} us, diverged: {m['diverged']}")

# The same run with a 20 % heavier plant than the model, and PD + gravity for comparison.
for name in ("hybrid", "pd_gravity"):
    r = simulate(make_controller(name, robot, **({"net": net} if name == "hybrid" else {})), Plant(robot, mass_scale=1.2),
                 motion)
    print(f"{name:10s} under +20 % mass: worst joint {max(r.metrics()['max_abs_error_deg']):.4f} deg")

result.write("hybrid_run")                            # metrics.json + timeseries.csv (conventions)
page = replay(robot, result.t, result.q, result.q_ref, html="hybrid_run/replay.html")
print(f"open {page} in a browser (self-contained, works offline); or: exo-pin view hybrid_run --open")

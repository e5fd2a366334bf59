"""Five-minute tour, part 1: a subject's leg in Pinocchio.

    python examples/tour_model.py
"""

import numpy as np

import exo_pin
from exo_pin.leg import dynamics as dyn

# A subject (paper units at the edge, SI inside) and its anthropometry, eqs (15)-(35).
subject = exo_pin.Subject.from_imperial(height_in=66, weight_lb=185)
robot = exo_pin.load_subject(subject)  # renders urdf/exo_leg.urdf.xacro, loads it into Pinocchio
print(robot.anthropometry.table())
print("URDF:", len(robot.urdf), "characters;", robot.visual_model.ngeoms, "visual geometries for meshcat")

# Dynamics on a Data that we own: M, V, G (eq 36), inverse and forward dynamics (eqs 37-40).
model, data = robot.model, robot.create_data()
q = np.radians([5.0, 40.0, 0.0, 60.0, 0.0, 10.0, 0.0])
v = np.radians([20.0, -60.0, 10.0, 90.0, 0.0, 30.0, 10.0])
a = np.radians([100.0, 200.0, 0.0, -300.0, 0.0, 50.0, 0.0])
M = dyn.mass_matrix(model, data, q)
V = dyn.coriolis_centrifugal(model, data, q, v)
G = dyn.gravity(model, data, q)
tau = dyn.inverse_dynamics(model, data, q, v, a)                        # M a + V + G
tau_f = dyn.inverse_dynamics(model, data, q, v, a, friction=robot.friction)  # + friction, eq (38)
print("eigenvalues of M:", np.round(np.linalg.eigvalsh(M), 4))
print("V:", np.round(V, 3), "\nG:", np.round(G, 3))
print("tau without / with friction:", np.round(tau, 3), np.round(tau_f, 3))
print("friction torques:", np.round(robot.friction.torque(v), 3))
print("ABA recovers a:", np.allclose(dyn.forward_dynamics(model, data, q, v, tau_f, friction=robot.friction), a))

# Any other URDF goes through the same path, e.g. the Panda from example-robot-data.
panda = exo_pin.load_example_robot("panda", geometry=False)
pdata = panda.create_data()
print("Panda:", panda.nq, "joints; G at neutral:", np.round(dyn.gravity(panda.model, pdata, panda.neutral()), 3))

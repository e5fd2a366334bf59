"""Every number printed in the paper that exo_pin uses or compares against, with its source.

Ground floor: this module imports nothing from the package, so any stage (the data set, the
controllers, the report) can read the paper's numbers without importing another stage. Values
are as printed, in the paper's units (degrees, inches, pounds) unless the name says otherwise;
where the print is doubtful, the comment says how it is read (see ``docs/paper-notes.md``).
"""

from __future__ import annotations

__all__ = [
    "TABLE2_SPEEDS_DEG_S",
    "TABLE2_HEIGHTS_IN",
    "TABLE2_WEIGHTS_LB",
    "TABLE2_MODES",
    "PAPER_SAMPLES",
    "PAPER_SPLIT",
    "PAPER_HIDDEN",
    "PAPER_N_PARAMETERS_PRINTED",
    "HYBRID_KP",
    "HYBRID_KV",
    "TABLE3",
    "FIG4_FRICTION",
    "TABLE6",
    "TABLE7",
    "TABLES_6_7",
    "CONTROLLER_NAMES",
]

# --- Table 2: the training-data grid ---------------------------------------------------------
TABLE2_SPEEDS_DEG_S: tuple[float, ...] = tuple(float(s) for s in range(10, 101, 10))
"""Table 2, joint velocities: 10, 20, ..., 100 deg/s."""
TABLE2_HEIGHTS_IN: tuple[float, ...] = (50.0, 55.0, 60.0, 70.0, 75.0)
"""Table 2, subject heights, inches (65 is not in the printed list)."""
TABLE2_WEIGHTS_LB: tuple[float, ...] = tuple(float(w) for w in range(150, 251, 10))
"""Table 2, subject weights: 150, 160, ..., 250 lb."""
TABLE2_MODES: tuple[str, ...] = ("sequential", "simultaneous")
"""Fig 10's two range-of-motion movements: one joint at a time, and all joints together."""

# --- Section 2 (the DNN) ---------------------------------------------------------------------
PAPER_SAMPLES = 43_560_880
"""Samples the paper recorded over Table 2's grid, before its tenfold downsampling."""
PAPER_SPLIT: tuple[float, float, float] = (0.70, 0.15, 0.15)
"""Training, validation and test fractions (MATLAB's dividerand)."""
PAPER_HIDDEN: tuple[int, ...] = (21, 14, 7)
"""Hidden layers of the 23-21-14-7-7 tanh network (Figs 6-7)."""
PAPER_N_PARAMETERS_PRINTED = 224
"""The paper's count of weights; a typo: 23-21-14-7-7 has 973 weights and biases."""

# --- Section 3 (the hybrid controller, eqs 45-48, Table 3) -----------------------------------
HYBRID_KP = 3000.0
"""The hybrid's proportional gain, N m/rad, every joint (section 3)."""
HYBRID_KV = 250.0
"""The hybrid's derivative gain (the paper's K_d), N m s/rad, every joint."""
TABLE3: tuple[tuple[str, ...], ...] = (("s^2", "1", "Kp"), ("s^1", "Kd", ""), ("s^0", "Kp", ""))
"""Table 3, the Routh array of eq (48), s^2 + Kd s + Kp, symbolically."""

# --- Fig 4: the friction demonstration (eqs 41-43) -------------------------------------------
FIG4_FRICTION = {
    "peak_torque_nm": 100.0,          # T_peak
    "breakaway_fraction": 0.15,       # T_brk = 0.15 T_peak
    "coulomb_fraction": 0.10,         # T_C = 0.1 T_peak
    "viscous_nm_s_per_rad": 5.0,      # f
    "breakaway_velocity_rad_s": 0.01,  # omega_brk
    "sweep_rad_s": 100.0,             # "omega = 100 rad/s": the plot's range
}
"""The single-joint values printed under Fig 4; the paper gives none for the robot's joints."""

# --- Tables 6 and 7: maximum |tracking error|, deg, joints 1-7 -------------------------------
CONTROLLER_NAMES = {"hybrid": "Hybrid DNN-PD controller", "ctc": "CTC", "mrctc": "MRCTC", "smc": "SMC",
                    "adaptive": "Adaptive Controller", "lqr": "LQR"}
"""The paper's names of the controllers it compares (Tables 6-7)."""

TABLE6 = {  # sequential movement
    "hybrid": (0.0558, 0.01642, 0.0304, 0.1115, 0.0240, 0.0501, 0.0344),
    "ctc": (0.1175, 0.0909, 0.0991, 0.1637, 0.1694, 0.1441, 0.1590),
    "mrctc": (0.1176, 0.0910, 0.0991, 0.1639, 0.1694, 0.1444, 0.1593),
    "smc": (0.0396, 0.0398, 0.0316, 0.0614, 0.0654, 0.0483, 0.0482),
    "adaptive": (0.0727, 0.0569, 0.0025, 0.0136, 0.0027, 0.0018, 0.0005),
    "lqr": (0.3240, 0.0589, 0.5050, 0.1760, 0.5220, 0.2400, 0.1780),
}
"""Table 6 as printed. The hybrid's joint 2 reads ".01642", one digit longer than every other
entry: either 0.01642 or a slip for 0.1642. It is kept as printed (the stricter reading)."""

TABLE7 = {  # simultaneous movement
    "hybrid": (0.1181, 0.0762, 0.0565, 0.1132, 0.0231, 0.0767, 0.0369),
    "ctc": (0.1175, 0.0909, 0.1041, 0.1637, 0.1697, 0.1467, 0.1734),
    "mrctc": (0.1176, 0.0910, 0.1041, 0.1639, 0.1697, 0.1470, 0.1736),
    "smc": (0.3966, 0.3988, 0.3165, 0.6142, 0.6545, 0.4838, 0.4842),
    "adaptive": (0.0378, 0.0762, 0.0365, 0.0208, 0.0726, 0.0022, 0.0010),
    "lqr": (0.6450, 0.1060, 0.8000, 0.2800, 0.6180, 0.3010, 0.8640),
}
"""Table 7 as printed (simultaneous movement)."""

TABLES_6_7 = {"sequential": ("Table 6", TABLE6), "simultaneous": ("Table 7", TABLE7)}
"""Movement -> (table label, table)."""

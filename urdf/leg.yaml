# The exoskeleton leg: joints, ranges of motion, actuators and friction. Read by the xacro
# template (limits, transmissions) and by exo_pin (friction, armature defaults, checks).
# Angles in degrees here (the ROM literature's unit); everything else SI.

# The anthropometric regressions are adult ones. Outside this envelope exo_pin refuses a
# subject: the Table 2 grid (1.27-1.91 m, 68-113 kg) sits well inside it, and across it
# every coefficient set keeps body density within 0.9-1.15 g/cm^3.
validity:
  height_m: [1.0, 2.3]
  mass_kg: [25.0, 250.0]

# Range of motion. Source, unless a joint says otherwise: American Academy of Orthopaedic
# Surgeons (1965) "Joint motion: method of measuring and recording", as tabulated in
# Norkin & White, Measurement of Joint Motion (5th ed., 2016), Appendix A.
# Effort limit = effort_per_kg * body mass: a little above the peak net joint moments of
# running and stair climbing (about 1-3 N m/kg; Winter 2009, ch. 5), so a controller that
# hits them is saturating for a reason. Velocity limits cover the fastest gait (knee
# about 800 deg/s in sprinting).
# Armature (reflected rotor inertia) = rotor_inertia * gear_ratio^2: a frameless BLDC rotor
# of 1e-6 kg m^2 behind a 100:1 harmonic drive gives 0.01 kg m^2. It is physics, and it
# keeps M regular at the hip gimbal singularity (hip flexion +-90 deg aligns joints 1, 3).
# Friction (eqs 41-43): T_C, T_brk and f follow the paper's Fig 4 ratios
# (T_C = 0.1 T_peak, T_brk = 0.15 T_peak, f = 0.05 T_peak per rad/s, omega_brk = 0.01 rad/s),
# with T_peak a per-joint torque scale of about a tenth of the joint's effort limit for the
# default subject (the paper gives no per-joint values).
joints:
  - name: hip_adduction
    paper: "hip abduction/adduction"
    axis: [1, 0, 0]
    lower_deg: -45.0    # abduction 45 (AAOS)
    upper_deg: 30.0     # adduction 30 (AAOS)
    effort_per_kg: 1.5
    velocity: 10.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 10.0
  - name: hip_flexion
    paper: "hip flexion/extension"
    axis: [0, -1, 0]
    lower_deg: -30.0    # extension 30 (AAOS)
    upper_deg: 120.0    # flexion 120 (AAOS)
    effort_per_kg: 2.5
    velocity: 12.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 20.0
  - name: hip_rotation
    paper: "hip internal/external rotation"
    axis: [0, 0, 1]
    lower_deg: -45.0    # external 45 (AAOS)
    upper_deg: 45.0     # internal 45 (AAOS)
    effort_per_kg: 1.0
    velocity: 10.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 5.0
  - name: knee_flexion
    paper: "knee flexion/extension"
    axis: [0, 1, 0]
    lower_deg: 0.0      # full extension (AAOS)
    upper_deg: 135.0    # flexion 135 (AAOS)
    effort_per_kg: 2.5
    velocity: 16.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 20.0
  - name: knee_rotation
    paper: "knee (tibial) internal rotation"
    axis: [0, 0, 1]
    lower_deg: -30.0    # tibial external rotation, knee flexed; AAOS lists none, reported
    upper_deg: 30.0     # ranges span 20-40 deg each way: exo_pin's choice
    effort_per_kg: 0.5
    velocity: 10.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 3.0
  - name: ankle_dorsiflexion
    paper: "ankle dorsiflexion/plantarflexion"
    axis: [0, -1, 0]
    lower_deg: -50.0    # plantarflexion 50 (AAOS)
    upper_deg: 20.0     # dorsiflexion 20 (AAOS)
    effort_per_kg: 2.0
    velocity: 12.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 10.0
  - name: ankle_inversion
    paper: "ankle pronation/supination"
    axis: [1, 0, 0]
    lower_deg: -15.0    # eversion 15 (AAOS)
    upper_deg: 35.0     # inversion 35 (AAOS)
    effort_per_kg: 0.8
    velocity: 10.0
    rotor_inertia: 1.0e-6
    gear_ratio: 100.0
    friction_torque_scale: 2.0

friction_ratios:         # paper, text under Fig 4
  coulomb: 0.1           # T_C = 0.1 T_peak
  breakaway: 0.15        # T_brk = 0.15 T_peak
  viscous_per_rad_s: 0.05   # f = 5 N m s/rad for T_peak = 100 N m
  breakaway_velocity: 0.01  # omega_brk, rad/s

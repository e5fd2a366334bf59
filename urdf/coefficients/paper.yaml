# Anthropometric coefficient set "paper": the seed paper's eqs (15)-(35).
# Every value carries its source. Units: fractions are dimensionless; densities are
# specific gravities (g/cm^3); the body-density regression takes height in inches and
# weight in pounds, exactly as eq (15) is printed.
name: paper
description: >-
  The paper's equations (15)-(35): Contini's body-density regression, segment densities
  read as offsets from body density (docs/paper-notes.md), segment volumes as fractions of
  body volume, segment lengths as fractions of height.
body_density:            # eq (15): B_d = a + b * H_in * W_lb^(-1/3), a specific gravity
  a: {value: 0.6905, source: "paper eq (15) (Contini 1972, rewritten for in and lb)"}
  b: {value: 0.0297, source: "paper eq (15)"}
segments:
  thigh:
    density_base: {value: 1.035, source: "paper eq (16)"}
    density_slope: {value: 0.814, source: "paper eq (16), read as slope on (B_d - 1): docs/paper-notes.md"}
    volume_fraction: {value: 0.0922, source: "paper eq (20)"}
    length_fraction: {value: 0.245, source: "paper eq (26), of height"}
    com_fraction: {value: 0.41, source: "paper eq (30), of segment length from the hip"}
    gyration_long: {value: 0.124, source: "paper eq (33), smallest radius -> long axis (docs/paper-notes.md)"}
    gyration_x: {value: 0.267, source: "paper eq (33)"}
    gyration_y: {value: 0.267, source: "paper eq (33)"}
  shank:
    density_base: {value: 1.065, source: "paper eq (17)"}
    density_slope: {value: 1.0, source: "paper eq (17), read as offset on (B_d - 1): docs/paper-notes.md"}
    volume_fraction: {value: 0.0464, source: "paper eq (21)"}
    length_fraction: {value: 0.285, source: "paper eq (27), of height (0.285 H is the knee height in Drillis-Contini; docs/paper-notes.md)"}
    com_fraction: {value: 0.393, source: "paper eq (31), of segment length from the knee"}
    gyration_long: {value: 0.114, source: "paper eq (34), smallest radius -> long axis (docs/paper-notes.md)"}
    gyration_x: {value: 0.281, source: "paper eq (34), first transverse entry -> anteroposterior axis"}
    gyration_y: {value: 0.275, source: "paper eq (34), second transverse entry -> mediolateral axis"}
  foot:
    density_base: {value: 1.071, source: "paper eq (18)"}
    density_slope: {value: 1.0, source: "paper eq (18), read as offset on (B_d - 1): docs/paper-notes.md"}
    volume_fraction: {value: 0.0124, source: "paper eq (22)"}
    length_fraction: {value: 0.152, source: "paper eq (28), of height (heel to toe)"}
    com_fraction: {value: 0.445, source: "paper eq (32), of foot length forward of the ankle"}
    gyration_long: {value: 0.124, source: "paper eq (35), smallest radius -> long (anteroposterior) axis"}
    gyration_x: {value: 0.245, source: "paper eq (35), second entry -> mediolateral axis"}
    gyration_y: {value: 0.257, source: "paper eq (35), third entry -> vertical axis"}
ankle_height_fraction: {value: 0.043, source: "paper eq (29), ankle axis to sole, of height"}
subtalar_fraction: {value: 0.5, source: "exo_pin choice: Table 1's a1 (joint 7 below the ankle axis) is not given; half the ankle height, where the subtalar axis lies"}
foot_breadth_fraction: {value: 0.055, source: "Drillis & Contini (1966) via Winter (2009) Fig 4.1, of height; visual geometry only"}

# Anthropometric coefficient set "de_leva": de Leva, P. (1996) Adjustments to Zatsiorsky-
# Seluyanov's segment inertia parameters. J Biomech 29(9):1223-1230, Table 4, male values.
# Segment lengths are de Leva's mean segment lengths over his mean male stature (1741 mm).
name: de_leva
description: >-
  de Leva (1996) Table 4, male: mass fractions, COM positions, sagittal/transverse/
  longitudinal radii of gyration; lengths as de Leva's mean lengths over mean stature.
body_density:
  a: {value: 0.6905, source: "Contini (1972) as in paper eq (15); cancels out of the masses here"}
  b: {value: 0.0297, source: "paper eq (15)"}
segments:
  thigh:
    density_base: {value: 1.0, source: "segment density = body density: fixed mass fraction"}
    density_slope: {value: 1.0, source: "segment density = body density: fixed mass fraction"}
    volume_fraction: {value: 0.1416, source: "de Leva (1996) Table 4, male"}
    length_fraction: {value: 0.2425, source: "de Leva (1996) Table 4: 422.2 mm / 1741 mm"}
    com_fraction: {value: 0.4095, source: "de Leva (1996) Table 4, from the hip joint centre"}
    gyration_long: {value: 0.149, source: "de Leva (1996) Table 4, longitudinal"}
    gyration_x: {value: 0.329, source: "de Leva (1996) Table 4, sagittal"}
    gyration_y: {value: 0.329, source: "de Leva (1996) Table 4, transverse"}
  shank:
    density_base: {value: 1.0, source: "segment density = body density"}
    density_slope: {value: 1.0, source: "segment density = body density"}
    volume_fraction: {value: 0.0433, source: "de Leva (1996) Table 4, male"}
    length_fraction: {value: 0.2493, source: "de Leva (1996) Table 4: 434.0 mm / 1741 mm"}
    com_fraction: {value: 0.4459, source: "de Leva (1996) Table 4, from the knee joint centre"}
    gyration_long: {value: 0.103, source: "de Leva (1996) Table 4, longitudinal"}
    gyration_x: {value: 0.255, source: "de Leva (1996) Table 4, sagittal"}
    gyration_y: {value: 0.249, source: "de Leva (1996) Table 4, transverse"}
  foot:
    density_base: {value: 1.0, source: "segment density = body density"}
    density_slope: {value: 1.0, source: "segment density = body density"}
    volume_fraction: {value: 0.0137, source: "de Leva (1996) Table 4, male"}
    length_fraction: {value: 0.1482, source: "de Leva (1996) Table 4: 258.1 mm / 1741 mm (heel to toe tip)"}
    com_fraction: {value: 0.4415, source: "de Leva (1996) Table 4 (measured from the heel; used here from the ankle, as the paper's eq (32))"}
    gyration_long: {value: 0.124, source: "de Leva (1996) Table 4, longitudinal"}
    gyration_x: {value: 0.245, source: "de Leva (1996) Table 4, transverse"}
    gyration_y: {value: 0.257, source: "de Leva (1996) Table 4, sagittal"}
ankle_height_fraction: {value: 0.039, source: "Drillis & Contini via Winter (2009) Fig 4.1; de Leva gives none"}
subtalar_fraction: {value: 0.5, source: "exo_pin choice, as in the paper set"}
foot_breadth_fraction: {value: 0.055, source: "Drillis & Contini via Winter (2009) Fig 4.1"}

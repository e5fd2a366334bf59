# Anthropometric coefficient set "winter": Winter, D.A. (2009) Biomechanics and Motor
# Control of Human Movement, 4th ed., Table 4.1 (Dempster via Miller & Nelson; Drillis &
# Contini segment lengths, Fig 4.1). Mass fractions are fixed: segment density equals body
# density (density_base 1, density_slope 1), so mass = volume_fraction * body mass.
name: winter
description: >-
  Winter (2009) Table 4.1 mass fractions, COM locations and radii of gyration; Drillis and
  Contini segment lengths (Winter Fig 4.1). Winter gives no longitudinal radius of gyration;
  those come from de Leva (1996).
body_density:
  a: {value: 0.6905, source: "Contini (1972) as in paper eq (15); cancels out of the masses here"}
  b: {value: 0.0297, source: "paper eq (15)"}
segments:
  thigh:
    density_base: {value: 1.0, source: "segment density = body density: fixed mass fraction"}
    density_slope: {value: 1.0, source: "segment density = body density: fixed mass fraction"}
    volume_fraction: {value: 0.100, source: "Winter (2009) Table 4.1, thigh mass / body mass"}
    length_fraction: {value: 0.245, source: "Drillis & Contini via Winter (2009) Fig 4.1 (0.530 H - 0.285 H)"}
    com_fraction: {value: 0.433, source: "Winter (2009) Table 4.1, from proximal"}
    gyration_long: {value: 0.149, source: "de Leva (1996) Table 4 (male); Winter gives none"}
    gyration_x: {value: 0.323, source: "Winter (2009) Table 4.1, about COM"}
    gyration_y: {value: 0.323, source: "Winter (2009) Table 4.1, about COM"}
  shank:
    density_base: {value: 1.0, source: "segment density = body density"}
    density_slope: {value: 1.0, source: "segment density = body density"}
    volume_fraction: {value: 0.0465, source: "Winter (2009) Table 4.1, leg mass / body mass"}
    length_fraction: {value: 0.246, source: "Drillis & Contini via Winter (2009) Fig 4.1 (0.285 H - 0.039 H)"}
    com_fraction: {value: 0.433, source: "Winter (2009) Table 4.1, from proximal"}
    gyration_long: {value: 0.103, source: "de Leva (1996) Table 4 (male); Winter gives none"}
    gyration_x: {value: 0.302, source: "Winter (2009) Table 4.1, about COM"}
    gyration_y: {value: 0.302, source: "Winter (2009) Table 4.1, about COM"}
  foot:
    density_base: {value: 1.0, source: "segment density = body density"}
    density_slope: {value: 1.0, source: "segment density = body density"}
    volume_fraction: {value: 0.0145, source: "Winter (2009) Table 4.1, foot mass / body mass"}
    length_fraction: {value: 0.152, source: "Drillis & Contini via Winter (2009) Fig 4.1"}
    com_fraction: {value: 0.50, source: "Winter (2009) Table 4.1 (ankle to metatarsal head II)"}
    gyration_long: {value: 0.124, source: "de Leva (1996) Table 4 (male); Winter gives none"}
    gyration_x: {value: 0.475, source: "Winter (2009) Table 4.1, about COM"}
    gyration_y: {value: 0.475, source: "Winter (2009) Table 4.1, about COM"}
ankle_height_fraction: {value: 0.039, source: "Drillis & Contini via Winter (2009) Fig 4.1"}
subtalar_fraction: {value: 0.5, source: "exo_pin choice, as in the paper set"}
foot_breadth_fraction: {value: 0.055, source: "Drillis & Contini via Winter (2009) Fig 4.1"}

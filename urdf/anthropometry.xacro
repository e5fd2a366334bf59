<?xml version="1.0"?>
<!--
  Anthropometry of the right leg, paper eqs (15)-(35): the ONE place these formulas live.
  The URDF template includes this file, and exo_pin.anthropometry evaluates it (through the
  xacro package) to fill its dataclasses, so Python and a ROS user's `xacro` agree by
  construction.

  Needs, before inclusion: properties height_m, mass_kg (SI) and coeffs (a coefficient set
  loaded from coefficients/*.yaml). Defines global properties, all SI:
    body_density (g/cm^3, a specific gravity), body_volume (m^3),
    thigh, shank, foot: dicts with density (g/cm^3), volume (m^3), mass (kg), length (m),
    com (m from the proximal joint), ixx/iyy/izz (kg m^2 about the COM, in the URDF link
    axes); ankle_height, subtalar_drop (Table 1's a1), foot_breadth (m).
-->
<anthropometry xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- eq (15): Contini's D = 0.69 + 0.9 h/w^(1/3) (h in m, w in kg) rewritten for inches and
       pounds. B_d is a specific gravity (g/cm^3), not lb/ft^3 as printed (docs/paper-notes.md). -->
  <xacro:property name="height_in" value="${height_m / 0.0254}"/>
  <xacro:property name="weight_lb" value="${mass_kg / 0.45359237}"/>
  <xacro:property name="body_density"
                  value="${coeffs['body_density']['a']['value'] + coeffs['body_density']['b']['value'] * height_in * weight_lb ** (-1.0 / 3.0)}"/>
  <!-- eq (19), in consistent units: kg over kg/m^3. -->
  <xacro:property name="body_volume" value="${mass_kg / (1000.0 * body_density)}"/>

  <!-- One segment: eqs (16)-(18) density, (20)-(22) volume, (23)-(25) mass, (26)-(28) length,
       (30)-(32) COM, (33)-(35) principal inertias. Densities are read as offsets from the
       body density, rho = base + slope (B_d - 1): read literally (base + slope B_d) the thigh
       would be denser than bone (docs/paper-notes.md). The smallest radius of gyration belongs to
       the segment's long axis, which is z for thigh and shank and x for the foot. -->
  <xacro:macro name="segment" params="seg long_axis">
    <xacro:property name="c" value="${coeffs['segments'][seg]}"/>
    <xacro:property name="rho" value="${c['density_base']['value'] + c['density_slope']['value'] * (body_density - 1.0)}"/>
    <xacro:property name="vol" value="${c['volume_fraction']['value'] * body_volume}"/>
    <xacro:property name="m" value="${1000.0 * rho * vol}"/>
    <xacro:property name="L" value="${c['length_fraction']['value'] * height_m}"/>
    <xacro:property name="i_long" value="${m * (c['gyration_long']['value'] * L) ** 2}"/>
    <xacro:property name="i_a" value="${m * (c['gyration_x']['value'] * L) ** 2}"/>
    <xacro:property name="i_b" value="${m * (c['gyration_y']['value'] * L) ** 2}"/>
    <xacro:property name="${seg}" scope="global"
                    value="${dict(density=rho, volume=vol, mass=m, length=L, com=c['com_fraction']['value'] * L,
                                  ixx=i_long if long_axis == 'x' else i_a,
                                  iyy=i_a if long_axis == 'x' else i_b,
                                  izz=i_b if long_axis == 'x' else i_long)}"/>
  </xacro:macro>
  <xacro:segment seg="thigh" long_axis="z"/>
  <xacro:segment seg="shank" long_axis="z"/>
  <xacro:segment seg="foot" long_axis="x"/>

  <!-- eq (29): ankle axis to sole; Table 1's a1 (joint 7 below the ankle axis) as a fraction of it. -->
  <xacro:property name="ankle_height" value="${coeffs['ankle_height_fraction']['value'] * height_m}"/>
  <xacro:property name="subtalar_drop" value="${coeffs['subtalar_fraction']['value'] * ankle_height}"/>
  <xacro:property name="foot_breadth" value="${coeffs['foot_breadth_fraction']['value'] * height_m}"/>
</anthropometry>

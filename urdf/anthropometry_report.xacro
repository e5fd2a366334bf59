<?xml version="1.0"?>
<!--
  Evaluates anthropometry.xacro for one subject and lists every quantity, SI. exo_pin reads
  this to build its anthropometry dataclasses, so the formulas exist once, in xacro.
    xacro anthropometry_report.xacro height_in:=70 weight_lb:=170
-->
<anthropometry xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="subject.xacro"/>
  <xacro:include filename="anthropometry.xacro"/>
  <quantity name="height_m" value="${height_m}"/>
  <quantity name="mass_kg" value="${mass_kg}"/>
  <quantity name="body_density" value="${body_density}"/>
  <quantity name="body_volume" value="${body_volume}"/>
  <quantity name="ankle_height" value="${ankle_height}"/>
  <quantity name="subtalar_drop" value="${subtalar_drop}"/>
  <quantity name="foot_breadth" value="${foot_breadth}"/>
  <xacro:macro name="segment_report" params="seg p">
    <segment name="${seg}">
      <quantity name="density" value="${p['density']}"/>
      <quantity name="volume" value="${p['volume']}"/>
      <quantity name="mass" value="${p['mass']}"/>
      <quantity name="length" value="${p['length']}"/>
      <quantity name="com" value="${p['com']}"/>
      <quantity name="ixx" value="${p['ixx']}"/>
      <quantity name="iyy" value="${p['iyy']}"/>
      <quantity name="izz" value="${p['izz']}"/>
    </segment>
  </xacro:macro>
  <xacro:segment_report seg="thigh" p="${thigh}"/>
  <xacro:segment_report seg="shank" p="${shank}"/>
  <xacro:segment_report seg="foot" p="${foot}"/>
</anthropometry>

<?xml version="1.0" encoding="UTF-8"?>
<!--
  Take a long box with both hands, one at each end, and lift it together.
  A start of issue 8's bimanual carry: carrying it across the table and
  setting it down level come with the bimanual_transport skill.
  World frame: origin at the centre of the table top, z up. Reference:
  docs/task-format.md.
-->
<task format="1" name="bimanual_carry">
  <description>
    Grasp a 30 cm long, 0.8 kg box lying across the table with both hands, one
    on each end, and lift it 5 cm with both, each hand carrying its share.
  </description>

  <hands>
    <hand role="left"/>
    <hand role="right"/>
  </hands>

  <scene>
    <!-- Resting on the table, long along y, between the two hands. -->
    <object name="box" shape="box" size="0.06 0.30 0.08" mass="0.8" friction="1.0"
            position="0.15 0.125 0.04" rpy="0 0 0" color="0.7 0.5 0.2 1"/>
  </scene>

  <states initial="grasp">
    <state id="grasp" skill="bimanual_grasp" hands="left right">
      <description>Both hands on the box's ends, closed with tactile confirmation.</description>
      <param name="object" value="box"/>
      <on outcome="success" goto="lift"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="lift" skill="bimanual_lift" hands="left right">
      <param name="object" value="box"/>
      <param name="height" value="0.05"/>
      <on outcome="success" goto="done"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <final id="done" outcome="success"/>
    <final id="failed" outcome="failure"/>
  </states>

  <success>
    <all>
      <holding object="box" hands="left right"/>
      <lifted object="box" height="0.03"/>
    </all>
  </success>
</task>

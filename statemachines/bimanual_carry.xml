<?xml version="1.0" encoding="UTF-8"?>
<!--
  Carry a long box with both hands (issue 8, seed 004): one hand on each end,
  lift it together, carry it level across the table in the cooperative
  dual-task space, set it down on a target, let go with both and retreat.
  World frame: origin at the centre of the table top, z up. Reference:
  docs/task-format.md.
-->
<task format="1" name="bimanual_carry">
  <description>
    Grasp a 30 cm long, 0.8 kg box lying across the table with both hands, one
    on each end (each hand closing on two opposite faces), lift it 5 cm with
    both, each hand carrying its share, carry it level 30 cm across the table
    to the goal, set it down there, open both hands and retreat.
  </description>

  <hands>
    <hand role="left"/>
    <hand role="right"/>
  </hands>

  <scene>
    <!-- Resting on the table, long along y, between the two hands. -->
    <object name="box" shape="box" size="0.06 0.30 0.08" mass="0.8" friction="1.0"
            position="0.15 -0.025 0.04" rpy="0 0 0" color="0.7 0.5 0.2 1"/>
    <!-- Where the box is set down: 30 cm along its long axis. -->
    <marker name="goal" position="0.15 0.275 0" size="0.08 0.32" color="0.6 0.6 0.6 1"/>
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
      <on outcome="success" goto="carry"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="carry" skill="bimanual_transport" hands="left right">
      <description>Relative pose held, level, on a minimum-jerk path over the goal.</description>
      <param name="object" value="box"/>
      <param name="target" value="goal"/>
      <on outcome="success" goto="set_down"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="set_down" skill="bimanual_place" hands="left right">
      <description>Straight down, level, until the table takes the weight.</description>
      <param name="object" value="box"/>
      <on outcome="success" goto="open_left"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="open_left" skill="release" hand="left">
      <param name="object" value="box"/>
      <on outcome="success" goto="open_right"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="open_right" skill="release" hand="right">
      <param name="object" value="box"/>
      <on outcome="success" goto="retreat_left"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="retreat_left" skill="retreat" hand="left">
      <on outcome="success" goto="retreat_right"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="retreat_right" skill="retreat" hand="right">
      <on outcome="success" goto="done"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <final id="done" outcome="success"/>
    <final id="failed" outcome="failure"/>
  </states>

  <success>
    <all>
      <at object="box" target="goal" tolerance="0.03"/>
      <not><holding object="box" hand="left"/></not>
      <not><holding object="box" hand="right"/></not>
    </all>
  </success>
</task>

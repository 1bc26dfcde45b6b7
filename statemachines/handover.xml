<?xml version="1.0" encoding="UTF-8"?>
<!--
  Seed 000's reach-grasp-regrasp-place (movements 1-4): pick a column standing on
  the left of the table with the left hand, hand it over to the right hand, and
  stand it on a round base on the right. World frame: origin at the centre of the
  table top, z up. Reference: docs/task-format.md.

  The hands are declared arm="any": a two-armed robot gives each role the arm
  that reaches its targets (left -> left, right -> right on dual_panda); a
  one-armed robot plays both roles with its one arm and runs its declared
  substitution of regrasp (put the column down on 'regrasp_spot', pick it up
  again).
-->
<task format="1" name="handover">
  <description>
    Pick a 4 x 4 x 12 cm column with the left hand, hand it to the right hand
    in front of the robot, and stand it on the round base on the right.
  </description>

  <hands>
    <hand role="left" arm="any"/>
    <hand role="right" arm="any"/>
  </hands>

  <scene>
    <object name="column" shape="box" size="0.04 0.04 0.12" mass="0.2" friction="1.0"
            position="0.15 0.3 0.06" rpy="0 0 0" color="0.2 0.4 0.8 1"/>
    <!-- Seed 000's movement 4 plugs the column into a round base: here it stands on one. -->
    <object name="base" shape="cylinder" size="0.05 0.10" mass="2.0" friction="1.0"
            position="0.15 -0.05 0.05" rpy="0 0 0" color="0.1 0.7 0.2 1"/>
    <!-- Only a robot of one arm uses it: where it sets the column down to grasp it again. -->
    <marker name="regrasp_spot" position="0.15 0.125 0" size="0.06 0.06" color="0.6 0.6 0.6 1"/>
  </scene>

  <states initial="pick">
    <composite id="pick" initial="approach">
      <state id="approach" skill="reach" hand="left">
        <param name="target" value="column"/>
        <param name="offset" value="0 0 0.12"/>
        <on outcome="success" goto="descend"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <state id="descend" skill="reach" hand="left">
        <param name="target" value="column"/>
        <on outcome="success" goto="grasp"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <state id="grasp" skill="haptic_grasp" hand="left">
        <param name="object" value="column"/>
        <on outcome="success" goto="picked"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <final id="picked" outcome="success"/>
      <final id="failed" outcome="failure"/>
      <on outcome="success" goto="lift"/>
      <on outcome="failure" goto="failed"/>
    </composite>

    <state id="lift" skill="lift" hand="left">
      <param name="object" value="column"/>
      <param name="height" value="0.15"/>
      <on outcome="success" goto="handover"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <!-- Movements 2-3 of seed 000: from the left hand to the right. -->
    <state id="handover" skill="regrasp" hands="left right">
      <param name="object" value="column"/>
      <param name="set_down" value="regrasp_spot"/>
      <on outcome="success" goto="put_down"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <!-- Movement 4: stand it on the base, the hand keeping the grasp it took. -->
    <state id="put_down" skill="place" hand="right">
      <param name="target" value="base"/>
      <param name="object" value="column"/>
      <param name="keep_orientation" value="true"/>
      <on outcome="success" goto="release"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="release" skill="release" hand="right">
      <on outcome="success" goto="retreat"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="retreat" skill="retreat" hand="right">
      <on outcome="success" goto="done"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <final id="done" outcome="success"/>
    <final id="failed" outcome="failure"/>
  </states>

  <success>
    <all>
      <at object="column" target="base" tolerance="0.03"/>
      <not><holding object="column" hand="right"/></not>
      <not><holding object="column" hand="left"/></not>
    </all>
  </success>
</task>

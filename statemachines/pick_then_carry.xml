<?xml version="1.0" encoding="UTF-8"?>
<!--
  One hand, then two (issue 8, deliver 5: "pick with one, carry with two"): the
  left hand picks a long box from the left of the table and puts it down in the
  middle, between the two arms; then both hands take it by its ends, lift it,
  carry it level across the table in the cooperative dual-task space (seed 004)
  and set it down on the goal. World frame: origin at the centre of the table
  top, z up. Reference: docs/task-format.md.
-->
<task format="1" name="pick_then_carry">
  <description>
    Pick a 5 x 30 x 6 cm box lying on the left of the table with the left hand
    (across its width, from above) and put it down in the middle; grasp it at
    both ends with both hands, lift it 5 cm together, carry it level to the
    goal, set it down there, open both hands and retreat.
  </description>

  <hands>
    <hand role="left"/>
    <hand role="right"/>
  </hands>

  <scene>
    <!-- Resting on the table, long along y, on the left. -->
    <object name="box" shape="box" size="0.05 0.30 0.06" mass="0.5" friction="1.0"
            position="0.2 0.33 0.03" rpy="0 0 0" color="0.3 0.6 0.7 1"/>
    <!-- Where one hand puts it down: between the arms, where both reach it. -->
    <marker name="middle" position="0.15 0.125 0" size="0.07 0.32" color="0.6 0.6 0.6 1"/>
    <!-- Where both hands set it down: 20 cm on along y. -->
    <marker name="goal" position="0.15 -0.075 0" size="0.07 0.32" color="0.1 0.7 0.2 1"/>
  </scene>

  <states initial="pick">
    <composite id="pick" initial="approach">
      <state id="approach" skill="reach" hand="left">
        <param name="target" value="box"/>
        <param name="offset" value="0 0 0.12"/>
        <on outcome="success" goto="descend"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <state id="descend" skill="reach" hand="left">
        <param name="target" value="box"/>
        <on outcome="success" goto="grasp"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <state id="grasp" skill="haptic_grasp" hand="left">
        <param name="object" value="box"/>
        <on outcome="success" goto="picked"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <final id="picked" outcome="success"/>
      <final id="failed" outcome="failure"/>
      <on outcome="success" goto="lift"/>
      <on outcome="failure" goto="failed"/>
    </composite>

    <state id="lift" skill="lift" hand="left">
      <param name="object" value="box"/>
      <param name="height" value="0.1"/>
      <on outcome="success" goto="to_middle"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="to_middle" skill="place" hand="left">
      <description>Down in the middle, long along y as it was picked.</description>
      <param name="target" value="middle"/>
      <param name="object" value="box"/>
      <on outcome="success" goto="let_go"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="let_go" skill="release" hand="left">
      <param name="object" value="box"/>
      <on outcome="success" goto="clear"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="clear" skill="retreat" hand="left">
      <on outcome="success" goto="aside"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <!-- Out of the right hand's way: each hand plans its approach clear of the other at
         its start, and the left one hovers over the box. -->
    <state id="aside" skill="reach" hand="left">
      <param name="target" value="middle"/>
      <param name="offset" value="0 0.2 0.2"/>
      <on outcome="success" goto="grasp_both"/>
      <on outcome="contact" goto="failed"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="grasp_both" skill="bimanual_grasp" hands="left right">
      <description>Both hands on the box's ends, closed with tactile confirmation.</description>
      <param name="object" value="box"/>
      <on outcome="success" goto="lift_both"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="lift_both" skill="bimanual_lift" hands="left right">
      <param name="object" value="box"/>
      <param name="height" value="0.05"/>
      <on outcome="success" goto="carry"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="carry" skill="bimanual_transport" hands="left right">
      <param name="object" value="box"/>
      <param name="target" value="goal"/>
      <on outcome="success" goto="set_down"/>
      <on outcome="failure" goto="failed"/>
    </state>

    <state id="set_down" skill="bimanual_place" hands="left right">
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

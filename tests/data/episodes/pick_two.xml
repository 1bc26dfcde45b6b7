<?xml version="1.0" encoding="UTF-8"?>
<!-- Two cubes, each moved to its own marker by the same fragment (move_object.xml). -->
<task format="1" name="pick_two">
  <description>Put cube_a on goal_a, then cube_b on goal_b, with one fragment.</description>
  <hands><hand role="primary"/></hands>
  <scene>
    <object name="cube_a" shape="box" size="0.05 0.05 0.05" mass="0.1" friction="1.0"
            position="0.1 0.0 0.025" color="0.8 0.2 0.2 1"/>
    <object name="cube_b" shape="box" size="0.05 0.05 0.05" mass="0.1" friction="1.0"
            position="0.0 -0.15 0.025" color="0.2 0.3 0.8 1"/>
    <marker name="goal_a" position="0.1 0.25 0"/>
    <marker name="goal_b" position="0.25 0.05 0" color="0.2 0.3 0.8 1"/>
  </scene>
  <states initial="move_a">
    <include href="move_object.xml" id="move_a">
      <arg name="object" value="cube_a"/>
      <arg name="goal" value="goal_a"/>
      <on outcome="success" goto="move_b"/>
      <on outcome="failure" goto="failed"/>
    </include>
    <include href="move_object.xml" id="move_b">
      <arg name="object" value="cube_b"/>
      <arg name="goal" value="goal_b"/>
      <on outcome="success" goto="done"/>
      <on outcome="failure" goto="failed"/>
    </include>
    <final id="done" outcome="success"/>
    <final id="failed" outcome="failure"/>
  </states>
  <success>
    <all>
      <at object="cube_a" target="goal_a" tolerance="0.03"/>
      <at object="cube_b" target="goal_b" tolerance="0.03"/>
      <not><holding object="cube_a" hand="primary"/></not>
      <not><holding object="cube_b" hand="primary"/></not>
    </all>
  </success>
</task>

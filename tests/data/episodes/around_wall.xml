<?xml version="1.0" encoding="UTF-8"?>
<!-- Plot tests (tests/test_plot.py): a reach to a, then a reach to b behind a 30 cm high
     wall between them, which the planner takes through a bounce posture (seed 000):
     the second reach's hand speed is biphasic. -->
<task format="1" name="around_wall">
  <hands><hand role="primary"/></hands>
  <scene>
    <object name="wall" shape="box" size="0.2 0.03 0.3" mass="5.0" friction="1.0"
            position="0.2 0.0 0.15"/>
    <marker name="a" position="0.2 -0.2 0"/>
    <marker name="b" position="0.2 0.2 0"/>
  </scene>
  <states initial="go">
    <composite id="go" initial="to_a">
      <state id="to_a" skill="reach" hand="primary">
        <param name="target" value="a"/>
        <param name="offset" value="0 0 0.1"/>
        <on outcome="success" goto="to_b"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <state id="to_b" skill="reach" hand="primary">
        <param name="target" value="b"/>
        <param name="offset" value="0 0 0.1"/>
        <on outcome="success" goto="there"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <final id="there" outcome="success"/>
      <final id="failed" outcome="failure"/>
      <on outcome="success" goto="done"/>
      <on outcome="failure" goto="stopped"/>
    </composite>
    <final id="done" outcome="success"/>
    <final id="stopped" outcome="failure"/>
  </states>
</task>

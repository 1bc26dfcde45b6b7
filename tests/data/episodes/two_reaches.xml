<?xml version="1.0" encoding="UTF-8"?>
<!-- Plot tests (tests/test_plot.py): two direct reaches in a composite, nothing in the
     way: each reach's hand speed is bell-shaped (seed 000 fig. 2). -->
<task format="1" name="two_reaches">
  <hands><hand role="primary"/></hands>
  <scene>
    <marker name="a" position="0.2 -0.2 0"/>
    <marker name="b" position="0.2 0.2 0"/>
  </scene>
  <states initial="go">
    <composite id="go" initial="to_a">
      <state id="to_a" skill="reach" hand="primary">
        <param name="target" value="a"/>
        <param name="offset" value="0 0 0.1"/>
        <param name="duration" value="1.0"/>
        <on outcome="success" goto="to_b"/>
        <on outcome="contact" goto="failed"/>
        <on outcome="failure" goto="failed"/>
      </state>
      <state id="to_b" skill="reach" hand="primary">
        <param name="target" value="b"/>
        <param name="offset" value="0 0 0.1"/>
        <param name="duration" value="1.0"/>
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

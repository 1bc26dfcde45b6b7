<?xml version="1.0" encoding="UTF-8"?>
<!-- Executor tests: a task that retries a poke that always ends in contact, at most twice. -->
<task format="1" name="bounded_poke">
  <hands><hand role="primary"/></hands>
  <scene>
    <object name="cube" shape="box" size="0.05 0.05 0.05" mass="0.1" friction="1.0"
            position="0.1 0.0 0.025"/>
  </scene>
  <states initial="poke">
    <state id="poke" skill="reach" hand="primary">
      <param name="target" value="cube"/>
      <param name="offset" value="0 0 -0.03"/>
      <param name="guarded" value="true"/>
      <param name="duration" value="1.0"/>
      <on outcome="success" goto="done"/>
      <on outcome="contact" goto="poke" max="2" exhausted="gave_up"/>
      <on outcome="failure" goto="done"/>
    </state>
    <final id="done" outcome="success"/>
    <final id="gave_up" outcome="failure"/>
  </states>
</task>

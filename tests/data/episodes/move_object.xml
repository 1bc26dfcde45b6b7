<?xml version="1.0" encoding="UTF-8"?>
<!--
  A fragment with arguments: pick ${object} up and put it down on ${goal}, with the
  hand ${hand}. Included twice by pick_two.xml (one fragment for two objects).
  A failed pick backs off and tries again, at most twice (a bounded transition).
-->
<composite format="1" id="move" initial="pick">
  <description>Pick an object up and put it down on a marker.</description>
  <arg name="object"/>
  <arg name="goal"/>
  <arg name="hand" default="primary"/>

  <composite id="pick" initial="approach">
    <state id="approach" skill="reach" hand="${hand}">
      <param name="target" value="${object}"/>
      <param name="offset" value="0 0 0.12"/>
      <on outcome="success" goto="descend"/>
      <on outcome="contact" goto="failed"/>
      <on outcome="failure" goto="failed"/>
    </state>
    <state id="descend" skill="reach" hand="${hand}">
      <param name="target" value="${object}"/>
      <param name="offset" value="0 0 0"/>
      <param name="guarded" value="false"/>
      <on outcome="success" goto="grasp"/>
      <on outcome="contact" goto="failed"/>
      <on outcome="failure" goto="failed"/>
    </state>
    <state id="grasp" skill="haptic_grasp" hand="${hand}">
      <param name="object" value="${object}"/>
      <on outcome="success" goto="picked"/>
      <on outcome="failure" goto="failed"/>
    </state>
    <final id="picked" outcome="success"/>
    <final id="failed" outcome="failure"/>
    <on outcome="success" goto="lift"/>
    <on outcome="failure" goto="back_off" max="2" exhausted="failed"/>
  </composite>

  <state id="back_off" skill="retreat" hand="${hand}">
    <param name="distance" value="0.1"/>
    <on outcome="success" goto="pick"/>
    <on outcome="failure" goto="failed"/>
  </state>

  <state id="lift" skill="lift" hand="${hand}">
    <param name="object" value="${object}"/>
    <param name="height" value="0.15"/>
    <on outcome="success" goto="carry"/>
    <on outcome="failure" goto="failed"/>
  </state>
  <state id="carry" skill="reach" hand="${hand}">
    <param name="target" value="${goal}"/>
    <param name="offset" value="0 0 0.2"/>
    <on outcome="success" goto="put_down"/>
    <on outcome="contact" goto="failed"/>
    <on outcome="failure" goto="failed"/>
  </state>
  <state id="put_down" skill="place" hand="${hand}">
    <param name="target" value="${goal}"/>
    <param name="object" value="${object}"/>
    <on outcome="success" goto="release"/>
    <on outcome="failure" goto="failed"/>
  </state>
  <state id="release" skill="release" hand="${hand}">
    <on outcome="success" goto="retreat"/>
    <on outcome="failure" goto="failed"/>
  </state>
  <state id="retreat" skill="retreat" hand="${hand}">
    <on outcome="success" goto="moved"/>
    <on outcome="failure" goto="failed"/>
  </state>
  <final id="moved" outcome="success"/>
  <final id="failed" outcome="failure"/>
</composite>

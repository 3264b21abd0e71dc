<?xml version="1.0" encoding="UTF-8"?>
<testsuites name="yps-acceptance" tests="2" failures="0" errors="1" time="<volatile>">
  <testsuite name="yps-acceptance.setup" tests="1" failures="0" errors="0" skipped="0" time="<volatile>" timestamp="<volatile>" hostname="<volatile>" id="0" package="yps-acceptance">
    <properties>
      <property name="dut_id" value="YPS-0003"/>
      <property name="station_id" value="bench-1"/>
      <property name="outcome" value="ERROR"/>
      <property name="marginal" value="false"/>
      <property name="wall_time_s" value="<volatile>"/>
      <property name="station_time_s" value="<volatile>"/>
      <property name="calibration_path" value="runs/calibration.yaml"/>
      <property name="calibration_sha256" value="cccccccccccccccccccccccccccccccccccccccccccccccccccccccccccccccc"/>
      <property name="calibration_source" value="calibration"/>
      <property name="operator" value="A. Tester &lt;qa&amp;co&gt;"/>
      <property name="procedure" value="yps-acceptance"/>
      <property name="procedure_sha256" value="aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"/>
      <property name="procedure_version" value="1.0"/>
      <property name="rig_sha256" value="bbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbbb"/>
      <property name="run_id" value="7"/>
      <property name="software_version" value="0.1.0"/>
    </properties>
    <testcase classname="yps-acceptance.setup" name="home" time="<volatile>">
      <system-out>station time <volatile> s, attempt 1
</system-out>
    </testcase>
  </testsuite>
  <testsuite name="yps-acceptance.main" tests="1" failures="0" errors="1" skipped="0" time="<volatile>" timestamp="<volatile>" hostname="<volatile>" id="1" package="yps-acceptance">
    <testcase classname="yps-acceptance.main" name="accuracy" time="<volatile>">
      <error type="ERROR" message="ERROR: stage: following error on axis z (&quot;x&quot; &gt; 0.5 mm)"></error>
      <system-out>station time <volatile> s, attempt 1
stage: following error on axis z (&quot;x&quot; &gt; 0.5 mm)
</system-out>
    </testcase>
  </testsuite>
</testsuites>

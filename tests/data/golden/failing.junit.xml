<?xml version="1.0" encoding="UTF-8"?>
<testsuites name="yps-acceptance" tests="5" failures="4" errors="0" time="<volatile>">
  <testsuite name="yps-acceptance.setup" tests="1" failures="0" errors="0" skipped="0" time="<volatile>" timestamp="<volatile>" id="0" package="yps-acceptance">
    <properties>
      <property name="dut_id" value="YPS-0002"/>
      <property name="station_id" value="bench-1"/>
      <property name="outcome" value="FAIL"/>
      <property name="marginal" value="false"/>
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
    <testcase classname="yps-acceptance.setup.home" name="home" time="<volatile>"/>
  </testsuite>
  <testsuite name="yps-acceptance.main" tests="4" failures="4" errors="0" skipped="0" time="<volatile>" timestamp="<volatile>" id="1" package="yps-acceptance">
    <properties>
      <property name="dut_id" value="YPS-0002"/>
      <property name="station_id" value="bench-1"/>
      <property name="outcome" value="FAIL"/>
      <property name="marginal" value="false"/>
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
    <testcase classname="yps-acceptance.main.accuracy" name="point_error_max_mm" time="<volatile>">
      <failure type="FAIL" message="point_error_max_mm = 7.909800125619463 mm, limit [0, 3] mm">point_error_max_mm = 7.909800125619463 mm, limit [0, 3] mm (statistic max)</failure>
    </testcase>
    <testcase classname="yps-acceptance.main.accuracy" name="point_error_rms_mm" time="<volatile>">
      <failure type="FAIL" message="point_error_rms_mm = 3.799544915956053 mm, limit &lt;= 1.5 mm">point_error_rms_mm = 3.799544915956053 mm, limit &lt;= 1.5 mm (statistic rms)</failure>
    </testcase>
    <testcase classname="yps-acceptance.main.accuracy" name="point_error_max_mm#2" time="<volatile>">
      <failure type="FAIL" message="point_error_max_mm = 5.620765091094176 mm, limit [0, 3] mm">point_error_max_mm = 5.620765091094176 mm, limit [0, 3] mm (statistic max)</failure>
    </testcase>
    <testcase classname="yps-acceptance.main.accuracy" name="point_error_rms_mm#2" time="<volatile>">
      <failure type="FAIL" message="point_error_rms_mm = 3.273264916532136 mm, limit &lt;= 1.5 mm">point_error_rms_mm = 3.273264916532136 mm, limit &lt;= 1.5 mm (statistic rms)</failure>
    </testcase>
  </testsuite>
</testsuites>

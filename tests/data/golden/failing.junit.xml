<?xml version="1.0" encoding="UTF-8"?>
<testsuites name="yps-acceptance" tests="3" failures="2" errors="0" time="<volatile>">
  <testsuite name="yps-acceptance.setup" tests="1" failures="0" errors="0" skipped="0" time="<volatile>" timestamp="<volatile>" hostname="<volatile>" id="0" package="yps-acceptance">
    <properties>
      <property name="dut_id" value="YPS-0002"/>
      <property name="station_id" value="bench-1"/>
      <property name="outcome" value="FAIL"/>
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
  <testsuite name="yps-acceptance.main" tests="2" failures="2" errors="0" skipped="0" time="<volatile>" timestamp="<volatile>" hostname="<volatile>" id="1" package="yps-acceptance">
    <properties>
      <property name="accuracy.point_error_max_mm.decision_rule" value="simple"/>
      <property name="accuracy.point_error_max_mm.pfa" value="0"/>
      <property name="accuracy.point_error_rms_mm.decision_rule" value="simple"/>
      <property name="accuracy.point_error_rms_mm.pfa" value="0"/>
      <property name="accuracy#2.point_error_max_mm.decision_rule" value="simple"/>
      <property name="accuracy#2.point_error_max_mm.pfa" value="0"/>
      <property name="accuracy#2.point_error_rms_mm.decision_rule" value="simple"/>
      <property name="accuracy#2.point_error_rms_mm.pfa" value="0"/>
    </properties>
    <testcase classname="yps-acceptance.main" name="accuracy" time="<volatile>">
      <failure type="FAIL" message="point_error_max_mm = 7.909800125619463 mm, limit [0, 3] mm">point_error_max_mm = 7.909800125619463 mm, limit [0, 3] mm (statistic max)</failure>
      <failure type="FAIL" message="point_error_rms_mm = 3.799544915956053 mm, limit &lt;= 1.5 mm">point_error_rms_mm = 3.799544915956053 mm, limit &lt;= 1.5 mm (statistic rms)</failure>
      <system-out>station time <volatile> s, attempt 1
point_error_max_mm = 7.909800125619463 mm, limit [0, 3] mm, statistic max: FAIL
point_error_rms_mm = 3.799544915956053 mm, limit &lt;= 1.5 mm, statistic rms: FAIL
</system-out>
    </testcase>
    <testcase classname="yps-acceptance.main" name="accuracy#2" time="<volatile>">
      <failure type="FAIL" message="point_error_max_mm = 5.620765091094176 mm, limit [0, 3] mm">point_error_max_mm = 5.620765091094176 mm, limit [0, 3] mm (statistic max)</failure>
      <failure type="FAIL" message="point_error_rms_mm = 3.273264916532136 mm, limit &lt;= 1.5 mm">point_error_rms_mm = 3.273264916532136 mm, limit &lt;= 1.5 mm (statistic rms)</failure>
      <system-out>station time <volatile> s, attempt 2
point_error_max_mm = 5.620765091094176 mm, limit [0, 3] mm, statistic max: FAIL
point_error_rms_mm = 3.273264916532136 mm, limit &lt;= 1.5 mm, statistic rms: FAIL
</system-out>
    </testcase>
  </testsuite>
</testsuites>

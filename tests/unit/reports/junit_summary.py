#!/usr/bin/env python3
"""An independent reader of our JUnit XML (python3's xml.etree, as a CI server
parses it): checks that the counts and times the suites declare agree with
their test cases, and prints one JSON summary for the C++ test to compare.

Usage: junit_summary.py FILE.xml   (exit 0 and the summary; 1 and why)
"""
import json
import sys
import xml.etree.ElementTree as ET

# Surefire times have millisecond resolution: a sum of n rounded times may
# differ from the rounded total by n/2 ms.
MS = 0.001


def main(path):
    root = ET.parse(path).getroot()
    problems = []
    suites = []
    totals = {"tests": 0, "failures": 0, "errors": 0}
    total_time = 0.0
    properties = 0
    conformity = 0
    for suite in root.findall("testsuite"):
        cases = []
        for case in suite.findall("testcase"):
            verdicts = [c.tag for c in case if c.tag in ("failure", "error", "skipped")]
            out = case.find("system-out")
            cases.append({
                "classname": case.get("classname"),
                "name": case.get("name"),
                "time": float(case.get("time")),
                "verdicts": verdicts,
                "system_out": out.text if out is not None else "",
            })
        # The run's properties (no dot in the name); STEP.MEASUREMENT.KEY
        # ones are a suite's conformity fields.
        names = [p.get("name") for p in suite.findall("properties/property")]
        properties += sum("." not in n for n in names)
        conformity += sum("." in n for n in names)
        declared = {k: int(suite.get(k)) for k in ("tests", "failures", "errors", "skipped")}
        counted = {
            "tests": len(cases),
            "failures": sum("failure" in c["verdicts"] for c in cases),
            "errors": sum("error" in c["verdicts"] for c in cases),
            "skipped": sum("skipped" in c["verdicts"] for c in cases),
        }
        if declared != counted:
            problems.append(f"{suite.get('name')}: declares {declared}, has {counted}")
        time = float(suite.get("time"))
        case_sum = sum(c["time"] for c in cases)
        if abs(time - case_sum) > MS * (len(cases) + 1):
            problems.append(f"{suite.get('name')}: time {time} but its cases add up to {case_sum}")
        for k in totals:
            totals[k] += counted[k]
        total_time += time
        suites.append({
            "name": suite.get("name"),
            "hostname": suite.get("hostname"),
            "timestamp": suite.get("timestamp"),
            "time": time,
            "cases": cases,
        })
    for k, v in totals.items():
        if int(root.get(k)) != v:
            problems.append(f"testsuites {k}={root.get(k)}, counted {v}")
    if abs(float(root.get("time")) - total_time) > MS * (len(suites) + 1):
        problems.append(f"testsuites time {root.get('time')}, suites add up to {total_time}")
    if problems:
        print("\n".join(problems))
        return 1
    print(json.dumps({"properties": properties, "conformity_properties": conformity, "suites": suites}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

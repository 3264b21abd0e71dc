// Writers: every report is a pure function of the Record, so rendering the
// same record twice gives the same bytes (no clock, host or locale is read).
//
// Errors: from_json throws std::invalid_argument naming the JSON path of the
// field, the value found and what was expected. The writers do not fail.
// Thread safety: pure functions, thread-safe.
#pragma once

#include <string>

#include "ypsrig/reports/record.hpp"

namespace ypsrig::reports {

// OpenHTF's JSON test record (openhtf/core/test_record.py as json_factory
// writes it, attachments by reference instead of inline data) with ypsrig's
// own fields under "ypsrig" keys: 2-space indent, fixed key order, shortest
// round-trip numbers, NaN as null (or the key left out, as OpenHTF does for
// an unset measured_value). record -> to_json -> from_json -> to_json is
// byte-identical. docs/records.md describes every field.
std::string to_json(const Record& r);
// One measurement's conformity keys as to_json writes them, as one compact
// JSON object: {"uncertainty": {...} | null, "decision": {...}} (the fleet
// server stores them in this shape).
std::string conformity_json(const Measurement& m);
Record from_json(const std::string& text);

// JUnit XML, Ant/Surefire flavour (Jenkins xunit junit-10.xsd): one
// <testsuite> per step group (hostname = station id, timestamp = the
// group's first step), one <testcase> per step execution (classname
// "<procedure>.<group>", name = step, "#<attempt>" for a retry, time = the
// step's station time; group steps are not test cases, so no time counts
// twice); a <failure> per failing measurement with value, limit and unit;
// <error> for an errored, aborted or timed-out step; <skipped> for a step
// that never ran; every measurement, passing ones too, in <system-out>; the
// run's identity as <properties> of the first suite only.
std::string to_junit(const Record& r);

// One self-contained HTML file (inline CSS and SVG, no script, no network):
// identity and verdict, measurement tables, plots, coefficient and per-axis
// error tables; @media print for A4.
std::string to_html(const Record& r);

// Long-format CSV (RFC 4180 quoting): one row per measurement, then one per
// raw observation; the `kind` column says which. Text cells go through
// csv_text_cell.
std::string to_csv(const Record& r);

// The one-page conformity certificate, PDF bytes (A4; cairo's PDF surface):
// unit, verdict, the decision rules, each measurand of every step's last
// attempt with value, U (k = 2), limit, acceptance limits, rule, PFA and
// outcome; traceability (procedure, rig, sensor, calibration and
// qualification files with their SHA-256, software version); an approval
// block. Its dates are the run's start (same record, same bytes). Throws
// std::runtime_error when cairo fails (out of memory).
std::string to_certificate_pdf(const Record& r);

// One text cell of every CSV ypsrig writes (record, pose, reconstruct, frames
// outputs). Against CSV injection (OWASP): a text that begins with '=', '+',
// '-', '@', a tab or a carriage return, and is not a plain number, gets a
// leading single quote, so a spreadsheet shows it as text instead of running
// it as a formula (`=HYPERLINK(...)` -> `'=HYPERLINK(...)`; `-1.5` stays).
// Then RFC 4180: quoted when it holds a comma, a quote, CR or LF.
std::string csv_text_cell(const std::string& s);

}  // namespace ypsrig::reports

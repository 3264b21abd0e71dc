// The one-page conformity certificate (PDF through cairo's PDF surface).
#include <cairo-pdf.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "ypsrig/foundation/utc.hpp"
#include "ypsrig/reports/writers.hpp"

namespace ypsrig::reports {

namespace {

// A4 in PDF points.
constexpr double kPageW = 595.276, kPageH = 841.89;
constexpr double kMargin = 42;

std::string meta(const Record& r, const std::string& k) {
  const auto it = r.metadata.find(k);
  return it == r.metadata.end() || it->second.empty() ? "-" : it->second;
}

std::string shown(double v, const char* f = "%.4g") {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

class Page {
 public:
  explicit Page(cairo_t* cr) : cr_(cr) {}
  void font(double size, bool bold = false) {
    cairo_select_font_face(cr_, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr_, size);
    size_ = size;
  }
  void text(double x, const std::string& s) {
    cairo_move_to(cr_, x, y_);
    cairo_show_text(cr_, s.c_str());
  }
  void line(const std::string& s, double x = kMargin) {
    text(x, s);
    newline();
  }
  void newline(double factor = 1.35) { y_ += size_ * factor; }
  void rule() {
    cairo_move_to(cr_, kMargin, y_ - size_ * 0.8);
    cairo_line_to(cr_, kPageW - kMargin, y_ - size_ * 0.8);
    cairo_set_line_width(cr_, 0.5);
    cairo_stroke(cr_);
  }
  double y() const { return y_; }

 private:
  cairo_t* cr_;
  double y_ = kMargin + 14;
  double size_ = 10;
};

}  // namespace

std::string to_certificate_pdf(const Record& r) {
  std::string out;
  cairo_surface_t* surface = cairo_pdf_surface_create_for_stream(append, &out, kPageW, kPageH);
  // Same record, same bytes: the document's dates are the run's, not now.
  const std::string date = iso_utc(r.start_time_millis);
  const std::string pdf_date = date.substr(0, 19) + "Z";  // cairo: YYYY-MM-DDThh:mm:ssZ
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_TITLE, "Certificate of conformity");
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_CREATOR, "ypsrig");
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_CREATE_DATE, pdf_date.c_str());
  cairo_pdf_surface_set_metadata(surface, CAIRO_PDF_METADATA_MOD_DATE, pdf_date.c_str());
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 0, 0, 0);
  Page p(cr);

  p.font(16, true);
  p.line("Certificate of conformity");
  p.font(9);
  p.line("Procedure " + meta(r, "procedure") + " version " + meta(r, "procedure_version") +
         ", run " + meta(r, "run_id"));
  p.newline(0.5);
  p.font(11, true);
  p.line("Unit " + (r.dut_id.empty() ? std::string("-") : r.dut_id) +
         "    Verdict: " + to_string(r.outcome));
  p.font(9);
  p.line("Station " + (r.station_id.empty() ? std::string("-") : r.station_id) + ", operator " +
         meta(r, "operator") + ", started " + date + ", finished " + meta(r, "finished_utc"));
  for (const auto& d : r.outcome_details) p.line(d.code + ": " + d.description);

  // The decision rules in use (ISO/IEC 17025 7.1.3: stated before the results).
  p.newline(0.4);
  p.font(10, true);
  p.line("Decision rule");
  p.font(8);
  bool guarded = false, simple = false;
  for (const auto& ph : r.phases)
    for (const auto& m : ph.measurements) (m.decision.rule == "guarded" ? guarded : simple) = true;
  if (guarded)
    p.line(
        "guarded (ISO 14253-1): conformance only inside the acceptance limits = tolerance "
        "limits moved inwards by w = guard_band x U;");
  if (guarded)
    p.line(
        "    beyond a tolerance limit by more than w: non-conformance; between: inconclusive "
        "(FAIL, or one retest).");
  if (simple)
    p.line(
        "simple (ILAC-G8): inside the tolerance limits conforms (measurands without an "
        "uncertainty: counts).");
  p.line(
      "U: expanded uncertainty, k = 2 (95 %); PFA: specific probability of false accept "
      "(JCGM 106).");

  // Measurands of every step's last attempt.
  p.newline(0.4);
  p.font(10, true);
  p.line("Results");
  p.font(7.5, true);
  // Widths for 7.5 pt text: a 31-character measurand, "0.006732 deg", "guarded w=1".
  const double cols[] = {kMargin,       kMargin + 62,  kMargin + 190, kMargin + 248, kMargin + 282,
                         kMargin + 328, kMargin + 376, kMargin + 432, kMargin + 470};
  const char* heads[] = {"Step",   "Measurand", "Value", "U (k=2)", "Limit",
                         "Accept", "Rule",      "PFA",   "Outcome"};
  for (int i = 0; i < 9; ++i) p.text(cols[i], heads[i]);
  p.newline();
  p.rule();
  p.font(7.5);
  std::map<std::string, int> last;
  for (const auto& ph : r.phases) last[ph.name] = std::max(last[ph.name], ph.attempt);
  for (const auto& ph : r.phases) {
    if (ph.attempt != last[ph.name]) continue;
    for (const auto& m : ph.measurements) {
      if (p.y() > kPageH - 200) break;  // one page: the approval block stays on it
      const std::string unit = m.units.suffix.empty() ? "" : " " + m.units.suffix;
      const std::string cells[] = {
          ph.name,
          m.name + (m.statistic.empty() ? "" : " (" + m.statistic + ")"),
          shown(m.measured_value) + unit,
          m.uncertainty ? shown(m.uncertainty->expanded, "%.3g") : "-",
          m.limits.describe(),
          m.decision.describe_acceptance(),
          m.decision.rule == "guarded" ? "guarded w=" + shown(m.decision.guard_band, "%g")
                                       : m.decision.rule,
          shown(m.decision.pfa, "%.2g"),
          std::string(to_string(m.outcome)) +
              (m.decision.outcome == "inconclusive" ? " (inconclusive)" : "")};
      for (int i = 0; i < 9; ++i) p.text(cols[i], cells[i]);
      p.newline();
    }
  }

  p.newline(0.6);
  p.font(10, true);
  p.line("Traceability");
  p.font(7.5);
  p.line("Software ypsrig " + meta(r, "software_version"));
  for (const char* k : {"procedure", "rig", "sensor", "calibration", "qualification"}) {
    const std::string path = meta(r, std::string(k) + "_path");
    const std::string sha = meta(r, std::string(k) + "_sha256");
    if (path == "-" && sha == "-") continue;
    p.line(std::string(k) + ": " + path + "  sha256 " + sha);
  }
  if (meta(r, "calibration_date") != "-")
    p.line("calibration date: " + meta(r, "calibration_date"));
  if (meta(r, "qualification_status") == "none")
    p.line("qualification: none (the rig was not qualified)");
  else if (meta(r, "qualification_status") != "-")
    p.line("qualification of " + meta(r, "qualification_date") + ", valid until " +
           meta(r, "qualification_valid_until") + ": " + meta(r, "qualification_status") +
           " when the run began");

  p.newline(1.0);
  p.font(10, true);
  p.line("Approval");
  p.font(9);
  p.newline(0.8);
  p.line(
      "Tested by: ______________________    Approved by: ______________________    Date: "
      "______________");
  p.newline(0.8);
  p.line("Signature: ______________________    Signature: ______________________");

  cairo_show_page(cr);
  cairo_destroy(cr);
  cairo_surface_finish(surface);
  const cairo_status_t st = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  if (st != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("certificate: cairo: ") + cairo_status_to_string(st));
  return out;
}

}  // namespace ypsrig::reports

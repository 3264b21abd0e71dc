// `ypsrig frames peaks|render`: raw TCD1304 line files (little-endian uint16,
// ccd.raw_elements per line, lines back to back, no header) to peak CSVs, and
// rendered lines for given LED positions.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "cli.hpp"
#include "ypsrig/reports/writers.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/config/csv.hpp"
#include "ypsrig/rig/config/sensor_file.hpp"
#include "ypsrig/solver/line_peaks.hpp"
#include "ypsrig/solver/line_render.hpp"

namespace ypsrig::cli {
namespace {

using rig::ConfigError;
using rig::csv_number;

// The sensor's CCD layout with an optional --elements override.
solver::CcdGeometry ccd_layout(const solver::Sensor& sensor, int elements) {
  solver::CcdGeometry ccd = sensor.ccd;
  if (elements > 0) ccd.raw_elements = elements;
  if (ccd.leading_elements + ccd.effective_pixels > ccd.raw_elements)
    throw ConfigError({"command line", 0, 0}, "--elements", std::to_string(ccd.raw_elements),
                      "at least leading + effective elements (" +
                          std::to_string(ccd.leading_elements + ccd.effective_pixels) +
                          ") per raw line");
  return ccd;
}

// All lines of a frames file; ConfigError for a missing, empty or truncated file.
std::vector<std::uint16_t> read_frames(const std::string& path, const solver::CcdGeometry& ccd) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError({path, 0, 0}, "", "", "a readable frames file");
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                         std::istreambuf_iterator<char>());
  const std::size_t line_bytes = static_cast<std::size_t>(ccd.raw_elements) * 2;
  const std::string layout = std::to_string(ccd.raw_elements) +
                             "-element lines of little-endian uint16 (" +
                             std::to_string(line_bytes) + " bytes each)";
  if (bytes.empty()) throw ConfigError({path, 0, 0}, "", "0 bytes", "at least one of " + layout);
  if (bytes.size() % line_bytes != 0)
    throw ConfigError({path, 0, 0}, "", std::to_string(bytes.size()) + " bytes",
                      "whole " + layout + "; line " +
                          std::to_string(bytes.size() / line_bytes + 1) + " is truncated at " +
                          std::to_string(bytes.size() % line_bytes) +
                          " bytes (wrong --elements or a truncated file)");
  std::vector<std::uint16_t> raw(bytes.size() / 2);
  for (std::size_t i = 0; i < raw.size(); ++i)
    raw[i] = static_cast<std::uint16_t>(bytes[2 * i] | (bytes[2 * i + 1] << 8));
  return raw;
}

solver::PeakMethod parse_method(const std::string& name) {
  for (const auto m : {solver::PeakMethod::kMatchedFilter, solver::PeakMethod::kGaussianFit,
                       solver::PeakMethod::kCentroid})
    if (name == solver::to_string(m)) return m;
  throw ConfigError({"command line", 0, 0}, "--method", name,
                    "one of matched_filter, gaussian_fit, centroid");
}

struct PeaksArgs {
  std::string sensor, frames, dark, output = "-", method = "matched_filter";
  int elements = 0;
};

int run_peaks(const PeaksArgs& a) {
  const solver::Sensor sensor = rig::load_sensor_file(a.sensor);
  const solver::CcdGeometry ccd = ccd_layout(sensor, a.elements);
  solver::PeakOptions options;
  options.method = parse_method(a.method);
  const auto raw = read_frames(a.frames, ccd);
  const auto per_line = static_cast<std::size_t>(ccd.raw_elements);
  std::vector<std::int32_t> dark;
  if (!a.dark.empty()) {
    // Average the dark lines in the signal domain.
    const auto dark_raw = read_frames(a.dark, ccd);
    const std::size_t lines = dark_raw.size() / per_line;
    std::vector<double> sum(static_cast<std::size_t>(ccd.effective_pixels), 0.0);
    for (std::size_t l = 0; l < lines; ++l) {
      const auto d =
          solver::prepare_dark_line(std::span(dark_raw).subspan(l * per_line, per_line), ccd);
      for (std::size_t j = 0; j < sum.size(); ++j) sum[j] += d.value()[j];
    }
    dark.resize(sum.size());
    for (std::size_t j = 0; j < sum.size(); ++j)
      dark[j] = static_cast<std::int32_t>(std::lround(sum[j] / static_cast<double>(lines)));
  }
  solver::LineScratch scratch(ccd);
  rig::AtomicOutput out(a.output);
  out.stream() << "line,u,width_px,peak,snr,status\n";
  for (std::size_t l = 0; l < raw.size() / per_line; ++l) {
    const auto r = solver::process_line(std::span(raw).subspan(l * per_line, per_line), ccd, dark,
                                        options, scratch);
    if (!r) throw ConfigError({a.frames, 0, 0}, "line " + std::to_string(l), "", r.error().message);
    out.stream() << l << "," << csv_number(r->u_px) << "," << csv_number(r->width_px) << ","
                 << csv_number(r->amplitude) << "," << csv_number(r->snr) << ","
                 << solver::to_string(r->status) << "\n";
  }
  out.commit();
  return kExitPass;
}

struct RenderArgs {
  std::string sensor, leds, output, truth;
  double integration_ms = 10, ambient = 0, intensity = 5e7, diameter_mm = 5;
  double focus_mm = 2000, aperture_mm = 4, psf_px = 1.0;
  double stray_fraction = 0, stray_shift_px = 60;
  std::uint64_t seed = 1;
};

int run_render(const RenderArgs& a) {
  const solver::Sensor sensor = rig::load_sensor_file(a.sensor);
  const auto table = rig::read_led_csv(a.leds);
  solver::RenderConditions c;
  c.integration_s = a.integration_ms * 1e-3;
  c.ambient_e_per_px_per_s = a.ambient;
  c.optics.focus_distance_mm = a.focus_mm;
  c.optics.aperture_mm = a.aperture_mm;
  c.optics.psf_sigma_px = a.psf_px;
  if (a.stray_fraction > 0) c.stray = solver::Reflection{a.stray_fraction, a.stray_shift_px, 3.0};
  const solver::Tcd1304Electronics electronics;
  if (!(a.integration_ms >= 0.01))
    throw ConfigError({"command line", 0, 0}, "--integration-ms", csv_number(a.integration_ms),
                      "at least 0.01 (the TCD1304 minimum of 10 us)");
  if (const auto ok = solver::validate_render_inputs(sensor.ccd, c, electronics); !ok)
    throw ConfigError({"command line", 0, 0}, ok.error().where, "",
                      "valid render settings (" + ok.error().message + ")");
  std::vector<solver::LineEmitter> leds;
  for (std::size_t r = 0; r < table.rows(); ++r) {
    solver::LineEmitter e;
    e.p_body_mm = solver::Vec3(table.number(r, "X"), table.number(r, "Y"), table.number(r, "Z"));
    e.intensity_e_per_s =
        table.has_column("intensity_e_per_s") ? table.number(r, "intensity_e_per_s") : a.intensity;
    e.diameter_mm =
        table.has_column("diameter_mm") ? table.number(r, "diameter_mm") : a.diameter_mm;
    if (!(e.intensity_e_per_s >= 0)) table.fail(r, "intensity_e_per_s", "a number >= 0");
    if (!(e.diameter_mm >= 0)) table.fail(r, "diameter_mm", "a number >= 0");
    leds.push_back(e);
  }
  std::mt19937_64 rng(a.seed);
  rig::AtomicOutput out(a.output);
  std::unique_ptr<rig::AtomicOutput> truth;
  if (!a.truth.empty()) {
    truth = std::make_unique<rig::AtomicOutput>(a.truth);
    truth->stream() << "line,led,unit,u\n";
  }
  std::size_t line = 0;
  for (std::size_t k = 0; k < leds.size(); ++k) {
    for (std::size_t i = 0; i < sensor.size(); ++i, ++line) {
      const solver::LineEmitter one[] = {leds[k]};
      const auto raw =
          solver::render_raw_line(sensor.units[i], sensor.ccd, one, c, electronics, rng);
      for (const std::uint16_t v : raw) {
        const char le[2] = {static_cast<char>(v & 0xff), static_cast<char>(v >> 8)};
        out.stream().write(le, 2);
      }
      if (truth) {
        const auto img = solver::line_image(sensor.units[i], sensor.ccd, leds[k], c);
        truth->stream() << line << "," << reports::csv_text_cell(table.text(k, "led")) << ","
                        << (i + 1) << "," << csv_number(img ? img->u_px : std::nan("")) << "\n";
      }
    }
  }
  out.commit();
  if (truth) truth->commit();
  return kExitPass;
}

}  // namespace

void add_frames_command(CLI::App& app, int& exit_code) {
  auto* frames = app.add_subcommand("frames", "Raw TCD1304 line files: find peaks, render lines");
  frames->require_subcommand(1);

  auto peaks_args = std::make_shared<PeaksArgs>();
  auto* peaks = frames->add_subcommand(
      "peaks", "Find the line image on each raw line -> CSV line,u,width_px,peak,snr,status");
  peaks->add_option("--sensor", peaks_args->sensor, "Sensor file (its CCD layout)")->required();
  peaks
      ->add_option("FRAMES", peaks_args->frames,
                   "Raw lines: little-endian uint16, --elements per line, back to back")
      ->required();
  peaks->add_option("-o,--output", peaks_args->output, "Output CSV ('-' = stdout)");
  peaks->add_option("--elements", peaks_args->elements,
                    "Elements per raw line (default: the sensor's CCD, 3694 for a TCD1304)");
  peaks->add_option("--dark", peaks_args->dark,
                    "Dark lines (LEDs off, same format), averaged and subtracted");
  peaks->add_option("--method", peaks_args->method,
                    "matched_filter (default), gaussian_fit or centroid");
  peaks->callback(
      [peaks_args, &exit_code] { exit_code = guarded([&] { return run_peaks(*peaks_args); }); });

  auto ra = std::make_shared<RenderArgs>();
  auto* render = frames->add_subcommand(
      "render", "Render the raw line each unit sees, one line per unit per LED (LED-major)");
  render->add_option("--sensor", ra->sensor, "Sensor file")->required();
  render
      ->add_option("--leds", ra->leds,
                   "CSV led,X,Y,Z (body frame, mm) [,intensity_e_per_s,diameter_mm]")
      ->required();
  render->add_option("-o,--output", ra->output, "Output frames file")->required();
  render->add_option("--truth", ra->truth, "Also write CSV line,led,unit,u (true centres)");
  render->add_option("--integration-ms", ra->integration_ms, "Integration time, ms (>= 0.01)");
  render->add_option("--seed", ra->seed, "Noise seed (same seed, same lines)");
  render->add_option("--ambient", ra->ambient, "Ambient light, e-/pixel/s");
  render->add_option("--intensity", ra->intensity,
                     "Default LED intensity: e-/s of the whole line image at 1 m on axis");
  render->add_option("--diameter-mm", ra->diameter_mm, "Default LED emitter diameter, mm");
  render->add_option("--focus-mm", ra->focus_mm, "Object depth in focus, mm");
  render->add_option("--aperture-mm", ra->aperture_mm, "Lens aperture width, mm");
  render->add_option("--psf-px", ra->psf_px, "Gaussian point spread sigma, pixels");
  render->add_option("--stray-fraction", ra->stray_fraction,
                     "Stray reflection: fraction of each image's light (0 = none)");
  render->add_option("--stray-shift-px", ra->stray_shift_px, "Stray reflection offset, pixels");
  render->callback([ra, &exit_code] { exit_code = guarded([&] { return run_render(*ra); }); });
}

}  // namespace ypsrig::cli

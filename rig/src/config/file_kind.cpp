#include "ypsrig/rig/config/file_kind.hpp"

namespace ypsrig::rig {

const char* to_string(FileKind k) {
  switch (k) {
    case FileKind::kProcedure:
      return "procedure";
    case FileKind::kRig:
      return "rig";
    case FileKind::kSensor:
      return "sensor";
    case FileKind::kCalibration:
      return "calibration";
    case FileKind::kRegisterMap:
      return "register map";
    case FileKind::kQualification:
      return "qualification";
    case FileKind::kUnknown:
      break;
  }
  return "unknown";
}

FileKind detect_file_kind(const YamlNode& doc) {
  if (!doc.is_map()) return FileKind::kUnknown;
  // First: a qualification file names its rig and procedure (`rig:`, `procedure:`)
  // under its own format.
  if (const auto f = doc.find("format");
      f && f->is_scalar() && f->scalar_text().rfind("ypsrig-qualification", 0) == 0)
    return FileKind::kQualification;
  if (doc.has("procedure")) return FileKind::kProcedure;
  // Before sensor: a rig file names its sensor under `sensor:`, and so does
  // a calibration file.
  if (doc.has("rig")) return FileKind::kRig;
  if (doc.has("map")) return FileKind::kRegisterMap;
  if (doc.has("format") || doc.has("model")) return FileKind::kCalibration;
  if (doc.has("sensor") && (doc.has("layout") || doc.has("units"))) return FileKind::kSensor;
  return FileKind::kUnknown;
}

void expect_file_kind(const YamlNode& doc, FileKind expected) {
  const FileKind got = detect_file_kind(doc);
  if (got == FileKind::kUnknown || got == expected) return;
  const std::string want = to_string(expected);
  throw ConfigError(
      doc.location(), "", "",
      "a " + want + " file: this is a " + to_string(got) + " file, not a " + want + " file");
}

}  // namespace ypsrig::rig

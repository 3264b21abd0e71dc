#include "run_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "ypsrig/foundation/digest.hpp"
#include "ypsrig/rig/config/config_error.hpp"
#include "ypsrig/rig/journal/run_models.hpp"

namespace ypsrig::rig::session_files {

namespace fs = std::filesystem;

std::string sha_or_empty(const std::string& path) {
  if (path.empty()) return "";
  auto h = ypsrig::sha256_file(path);
  return h ? *h : "";
}

std::string absolute_or_empty(const std::string& path) {
  if (path.empty()) return "";
  std::error_code ec;
  const auto p = fs::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
}

void CreatedPaths::folder(const std::string& dir, const std::string& option) {
  std::error_code ec;
  for (fs::path p = fs::absolute(dir, ec); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    folders_.push_back(p);
    if (p == p.parent_path()) break;
  }
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw ConfigError({"command line", 0, 0}, option, dir, "a folder (it is a file)");
  fs::create_directories(dir, ec);
  if (ec)
    throw ConfigError({"command line", 0, 0}, option, dir,
                      "a folder ypsrig can create (" + ec.message() + ")");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw ConfigError({"command line", 0, 0}, option, dir,
                      "a folder ypsrig can write to (" + std::string(strerror(errno)) + ")");
}

void CreatedPaths::file(const std::string& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) files_.push_back(file);
}

void CreatedPaths::keep() {
  folders_.clear();
  files_.clear();
}

CreatedPaths::~CreatedPaths() {
  std::error_code ec;
  for (const auto& f : files_)
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(f + suffix, ec);
  for (const auto& d : folders_) fs::remove(d, ec);  // only empty ones go
}

std::string RunLock::path(const std::string& db, journal::RunId run) {
  return db + ".run-" + std::to_string(run) + ".lock";
}

void RunLock::hold(const std::string& file) {
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ >= 0 && ::flock(fd_, LOCK_EX | LOCK_NB) == 0) {
    path_ = file;
    return;
  }
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool RunLock::held_by_another(const std::string& file) {
  const int fd = ::open(file.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;  // none: the run ended, or an older ypsrig ran it
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  if (!held) ::unlink(file.c_str());
  ::close(fd);
  return held;
}

RunLock::~RunLock() {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());
  ::close(fd_);
}

Result<void> journal_what_the_run_uses(journal::Journal& j, journal::RunId run,
                                       const std::string& procedure_path,
                                       const std::string& rig_path, const RigDescription& desc,
                                       const std::optional<CalibrationFile>& calibration,
                                       const std::string& calibration_path) {
  namespace jr = journal;
  const std::string calibration_sha = sha_or_empty(calibration_path);
  if (auto r = j.add_sensor_model(
          run, calibration
                   ? jr::calibration_file_record(*calibration, calibration_path, calibration_sha)
                   : jr::rig_sensor_record(desc.sensor, desc.sensor_file,
                                           sha_or_empty(desc.sensor_file)));
      !r)
    return r;
  const auto rig_xy = jr::placement_record("rig", "", 0, desc.mount.value_or(solver::Rigid{}),
                                           desc.base.value_or(solver::Rigid{}), std::nan(""));
  if (auto r = j.add_placement(run, rig_xy); !r) return r;
  std::vector<jr::LedRecord> leds;
  for (std::size_t i = 0; i < desc.leds.leds.size(); ++i) {
    const auto& p = desc.leds.leds[i].position_world_mm;
    leds.push_back({static_cast<int>(i), desc.leds.leds[i].name, {p.x(), p.y(), p.z()}});
  }
  if (auto r = j.set_leds(run, leds); !r) return r;
  for (const auto& [name, path] : {std::pair<std::string, std::string>{"procedure", procedure_path},
                                   {"rig", rig_path},
                                   {"sensor", desc.sensor_file},
                                   {"calibration", calibration_path},
                                   {"qualification", desc.qualification_file}}) {
    if (path.empty()) continue;
    if (auto r = j.add_attachment(run, jr::file_attachment(name, path, "application/yaml")); !r)
      return r;
  }
  return {};
}

}  // namespace ypsrig::rig::session_files

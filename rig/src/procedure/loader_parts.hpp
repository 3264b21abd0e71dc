// What the procedure loader's files share (internal to rig/src/procedure):
// loader.cpp parses the file and most step kinds, track_loader.cpp the
// `track` step's body, top_level_loader.cpp `requires:` and `qualification:`.
// Errors: ConfigError at the node's location.
#pragma once

#include <string>
#include <vector>

#include "ypsrig/rig/config/yaml_reader.hpp"
#include "ypsrig/rig/procedure/procedure.hpp"

namespace ypsrig::rig::procedure::detail {

// "an axis: ..." and, for a near miss such as `yaw`, the key meant.
std::string axis_expected(const std::string& key);
// One pose: a list of numbers in the order of `axes`, or a mapping of axis
// keys (mm; *_deg keys in degrees, radians in the pose).
PlannedPose parse_pose_row(const YamlNode& item, const std::vector<AxisKind>& axes);
// A track step's body without its name and limits.
TrackStep parse_track_body(const YamlNode& body);
// The procedure's `requires:` and `qualification:` mappings.
Requirements parse_requirements(const YamlNode& n);
QualificationPolicy parse_qualification_policy(const YamlNode& n);

}  // namespace ypsrig::rig::procedure::detail

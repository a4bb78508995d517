// A small YAML reader for configuration and calibration files: block maps, block sequences
// ("- item"), flow sequences ("[a, b]", also spread over several lines as in EuRoC's sensor.yaml),
// scalars with optional quotes, comments, and the "%YAML:1.0" line of OpenCV-style files.
// Not supported (reported as an error, never guessed): anchors, tags, multi-line strings, flow maps.
//
// Why not cv::FileStorage: it rejects YAML without the "%YAML:1.0" header (Kalibr and ROS files have
// none), while rosparam rejects files with it; this reader takes both.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace mono_msckf {

struct YamlNode {
  enum class Kind { kNull, kScalar, kSequence, kMap };
  Kind kind = Kind::kNull;
  std::string scalar;                                    // kScalar
  std::vector<YamlNode> items;                           // kSequence
  std::vector<std::pair<std::string, YamlNode>> fields;  // kMap, in file order
  int line = 0;                                          // 1-based source line, for messages

  // Child of a map by name; nullptr if absent or not a map.
  const YamlNode* child(const std::string& name) const;
  // Follows a '/'-separated path of map keys; nullptr if any step is absent.
  const YamlNode* find(const std::string& path) const;
};

// Parses YAML text. On error returns false and sets *error to "line N: reason".
bool parseYaml(const std::string& text, YamlNode* root, std::string* error);
// Reads and parses a file; errors name the file.
bool loadYamlFile(const std::string& path, YamlNode* root, std::string* error);

}  // namespace mono_msckf

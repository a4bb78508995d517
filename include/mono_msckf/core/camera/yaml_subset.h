// A reader for the small subset of YAML that calibration files use (EuRoC sensor.yaml, Kalibr
// camchain/imu yaml): block mappings by indentation, block sequences ("- item"), flow sequences
// ("[1, 2, [3, 4]]", possibly spread over lines), plain or quoted scalars, comments, "%YAML" and
// "---" lines. cv::FileStorage refuses files without a "%YAML:1.0" header (Kalibr writes none), and
// a new dependency is not worth two file formats, hence this reader. Anchors, tags, multi-line
// strings and flow mappings with content are not supported (reported as errors, never guessed).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace mono_msckf {

class YamlNode {
 public:
  enum class Kind { kNull, kScalar, kSequence, kMap };

  Kind kind() const { return kind_; }
  bool isNull() const { return kind_ == Kind::kNull; }
  bool isScalar() const { return kind_ == Kind::kScalar; }
  bool isSequence() const { return kind_ == Kind::kSequence; }
  bool isMap() const { return kind_ == Kind::kMap; }

  const std::string& scalar() const { return scalar_; }
  const std::vector<YamlNode>& items() const { return items_; }
  const std::vector<std::pair<std::string, YamlNode>>& entries() const { return entries_; }
  // Child of a map by key; null when absent (or when this is not a map).
  const YamlNode* find(const std::string& key) const;

  // Conversions; false (and *out untouched) when the node does not hold that type.
  bool asDouble(double* out) const;
  bool asInt(int* out) const;
  // A flat sequence of numbers (e.g. [fu, fv, cu, cv]).
  bool asDoubles(std::vector<double>* out) const;
  // Numbers of a sequence of sequences (Kalibr's T_cam_imu) or of a flat sequence, row-major.
  bool asFlatDoubles(std::vector<double>* out) const;

  static YamlNode makeScalar(std::string s);
  static YamlNode makeSequence();
  static YamlNode makeMap();
  void push(YamlNode item) { items_.push_back(std::move(item)); }
  void set(std::string key, YamlNode value) { entries_.emplace_back(std::move(key), std::move(value)); }

 private:
  Kind kind_ = Kind::kNull;
  std::string scalar_;
  std::vector<YamlNode> items_;
  std::vector<std::pair<std::string, YamlNode>> entries_;
};

// Parses text; false with a message naming the line on anything outside the subset.
bool parseYamlSubset(const std::string& text, YamlNode* root, std::string* error);
bool loadYamlSubsetFile(const std::string& path, YamlNode* root, std::string* error);

}  // namespace mono_msckf

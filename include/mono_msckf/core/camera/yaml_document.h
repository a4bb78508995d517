// A parsed YAML document (calibration files: EuRoC sensor.yaml, Kalibr camchain / imu yaml; the
// offline runner's config) as a small immutable tree with the typed accessors the readers need.
// Parsing is yaml-cpp's (full YAML 1.2, anchors included); this layer adds what the readers rely
// on: the document must be a mapping, a key repeated in one mapping is an error (yaml-cpp keeps one
// silently: a calibration with two `intrinsics` keys must not load), and parse errors name the line.
// OpenCV's "%YAML:1.0" first line (EuRoC files), which is not a YAML directive, is accepted.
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

// Parses text; false with a message naming the line (1-based) on a syntax error, a duplicate key
// or a document that is not a mapping.
bool parseYaml(const std::string& text, YamlNode* root, std::string* error);
// As parseYaml; messages start with the path.
bool loadYamlFile(const std::string& path, YamlNode* root, std::string* error);

}  // namespace mono_msckf

// ParamSource over a YAML document (the offline runner's config file, EuRoC sensor.yaml files),
// parsed by yaml-cpp into the calibration readers' tree (core/camera/yaml_document.h).
#pragma once

#include <string>

#include "mono_msckf/core/camera/yaml_document.h"
#include "mono_msckf/core/config/param_source.h"

namespace mono_msckf {

class YamlParamSource : public ParamSource {
 public:
  YamlParamSource() = default;
  YamlParamSource(YamlNode root, std::string name) : root_(std::move(root)), name_(std::move(name)) {}
  // Loads a file; false with *error naming the file and line on a parse error.
  static bool fromFile(const std::string& path, YamlParamSource* out, std::string* error);
  static bool fromText(const std::string& text, const std::string& name, YamlParamSource* out, std::string* error);

  bool has(const std::string& key) const override;
  bool getDouble(const std::string& key, double* value, std::string* why) const override;
  bool getInt(const std::string& key, int* value, std::string* why) const override;
  bool getBool(const std::string& key, bool* value, std::string* why) const override;
  bool getString(const std::string& key, std::string* value, std::string* why) const override;
  bool getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const override;
  std::string describe() const override { return name_; }
  std::vector<std::string> keysUnder(const std::string& prefix) const override;

  // Follows a '/'-separated key path; nullptr if a step is missing.
  const YamlNode* node(const std::string& key) const;

 private:
  const YamlNode* scalar(const std::string& key, std::string* why) const;

  YamlNode root_;
  std::string name_;
};

}  // namespace mono_msckf

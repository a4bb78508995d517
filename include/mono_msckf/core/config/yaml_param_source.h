// ParamSource over a parsed YAML document (the offline runner's config, EuRoC sensor.yaml files).
#pragma once

#include <string>

#include "mono_msckf/core/config/param_source.h"
#include "mono_msckf/core/config/yaml_node.h"

namespace mono_msckf {

class YamlParamSource : public ParamSource {
 public:
  YamlParamSource(YamlNode root, std::string name) : root_(std::move(root)), name_(std::move(name)) {}
  // Loads a file; false with *error naming the file and line on a parse error.
  static bool fromFile(const std::string& path, YamlParamSource* out, std::string* error);

  bool has(const std::string& key) const override;
  bool getDouble(const std::string& key, double* value, std::string* why) const override;
  bool getInt(const std::string& key, int* value, std::string* why) const override;
  bool getBool(const std::string& key, bool* value, std::string* why) const override;
  bool getString(const std::string& key, std::string* value, std::string* why) const override;
  bool getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const override;
  std::string describe() const override { return name_; }

  const YamlNode& root() const { return root_; }

 private:
  const YamlNode* scalarNode(const std::string& key, std::string* why) const;

  YamlNode root_;
  std::string name_;
};

// Strict scalar conversions shared by the YAML and ROS sources (whole string must parse).
bool parseDoubleStrict(const std::string& s, double* value);
bool parseIntStrict(const std::string& s, int* value);
bool parseBoolStrict(const std::string& s, bool* value);

}  // namespace mono_msckf

// ParamSource with command-line overrides on top of another source (scripts/offline --set
// estimator/max_clones=30): a run with one changed value needs no edited copy of the config file.
// Each value is read as YAML ("true", "1.5e-3", "[1, 2]"), so it means what it would in the file.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mono_msckf/core/config/yaml_param_source.h"

namespace mono_msckf {

class OverrideParamSource : public ParamSource {
 public:
  explicit OverrideParamSource(const ParamSource& base) : base_(base) {}
  // "section/key=value"; false with *error when it is not of that form or the value is not YAML.
  bool set(const std::string& assignment, std::string* error);

  bool has(const std::string& key) const override;
  bool getDouble(const std::string& key, double* value, std::string* why) const override;
  bool getInt(const std::string& key, int* value, std::string* why) const override;
  bool getBool(const std::string& key, bool* value, std::string* why) const override;
  bool getString(const std::string& key, std::string* value, std::string* why) const override;
  bool getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const override;
  std::string describe() const override;
  std::vector<std::string> keysUnder(const std::string& prefix) const override;

 private:
  // The override's one-value document, or nullptr when the key is not overridden.
  const YamlParamSource* find(const std::string& key) const;

  const ParamSource& base_;
  std::map<std::string, YamlParamSource> overrides_;  // key -> document {v: value}
};

}  // namespace mono_msckf

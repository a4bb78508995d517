#include "mono_msckf/core/config/override_param_source.h"

#include <algorithm>

namespace mono_msckf {

bool OverrideParamSource::set(const std::string& assignment, std::string* error) {
  const auto eq = assignment.find('=');
  const std::string key = assignment.substr(0, eq);
  if (eq == std::string::npos || key.empty() || key.front() == '/' || key.back() == '/') {
    *error = "'" + assignment + "' is not of the form section/key=value";
    return false;
  }
  const std::string section = key.substr(0, key.find('/'));
  const bool listed = section == "frontend" || section == "estimator" || section == "ros";
  // Outside the listed sections no list reports an unknown key: a typo would be ignored.
  if (!listed && !base_.has(key)) {
    *error = "--set " + key + ": no such key in " + base_.describe() + " (options are under frontend/, estimator/, ros/)";
    return false;
  }
  YamlParamSource doc;
  if (!YamlParamSource::fromText("v: " + assignment.substr(eq + 1), "--set " + key, &doc, error)) return false;
  if (!doc.has("v")) {
    *error = "--set " + key + ": no value given";
    return false;
  }
  overrides_[key] = doc;
  return true;
}

const YamlParamSource* OverrideParamSource::find(const std::string& key) const {
  const auto it = overrides_.find(key);
  return it == overrides_.end() ? nullptr : &it->second;
}

bool OverrideParamSource::has(const std::string& key) const {
  const YamlParamSource* o = find(key);
  return o ? o->has("v") : base_.has(key);
}

bool OverrideParamSource::getDouble(const std::string& key, double* value, std::string* why) const {
  const YamlParamSource* o = find(key);
  return o ? o->getDouble("v", value, why) : base_.getDouble(key, value, why);
}

bool OverrideParamSource::getInt(const std::string& key, int* value, std::string* why) const {
  const YamlParamSource* o = find(key);
  return o ? o->getInt("v", value, why) : base_.getInt(key, value, why);
}

bool OverrideParamSource::getBool(const std::string& key, bool* value, std::string* why) const {
  const YamlParamSource* o = find(key);
  return o ? o->getBool("v", value, why) : base_.getBool(key, value, why);
}

bool OverrideParamSource::getString(const std::string& key, std::string* value, std::string* why) const {
  const YamlParamSource* o = find(key);
  return o ? o->getString("v", value, why) : base_.getString(key, value, why);
}

bool OverrideParamSource::getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const {
  const YamlParamSource* o = find(key);
  return o ? o->getDoubleList("v", value, why) : base_.getDoubleList(key, value, why);
}

std::string OverrideParamSource::describe() const {
  return overrides_.empty() ? base_.describe() : base_.describe() + " with --set overrides";
}

std::vector<std::string> OverrideParamSource::keysUnder(const std::string& prefix) const {
  std::vector<std::string> keys = base_.keysUnder(prefix);
  for (const auto& o : overrides_)
    if (o.first.compare(0, prefix.size() + 1, prefix + "/") == 0 &&
        std::find(keys.begin(), keys.end(), o.first) == keys.end())
      keys.push_back(o.first);
  return keys;
}

}  // namespace mono_msckf

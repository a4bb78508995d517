#include "mono_msckf/core/config/yaml_param_source.h"

#include <cmath>

namespace mono_msckf {

bool YamlParamSource::fromFile(const std::string& path, YamlParamSource* out, std::string* error) {
  YamlNode root;
  if (!loadYamlFile(path, &root, error)) return false;
  *out = YamlParamSource(std::move(root), path);
  return true;
}

bool YamlParamSource::fromText(const std::string& text, const std::string& name, YamlParamSource* out,
                               std::string* error) {
  YamlNode root;
  if (!parseYaml(text, &root, error)) return false;
  *out = YamlParamSource(std::move(root), name);
  return true;
}

const YamlNode* YamlParamSource::node(const std::string& key) const {
  const YamlNode* n = &root_;
  std::size_t start = 0;
  while (n) {
    const std::size_t slash = key.find('/', start);
    const std::string part = key.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    if (!part.empty()) n = n->find(part);
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return n;
}

namespace {
void collectLeaves(const YamlNode& n, const std::string& path, std::vector<std::string>* out) {
  if (!n.isMap()) {
    out->push_back(path);
    return;
  }
  for (const auto& e : n.entries()) collectLeaves(e.second, path.empty() ? e.first : path + "/" + e.first, out);
}
}  // namespace

std::vector<std::string> YamlParamSource::keysUnder(const std::string& prefix) const {
  std::vector<std::string> out;
  const YamlNode* n = node(prefix);
  if (n && n->isMap()) collectLeaves(*n, prefix, &out);
  return out;
}

bool YamlParamSource::has(const std::string& key) const {
  const YamlNode* n = node(key);
  return n && !n->isNull();
}

const YamlNode* YamlParamSource::scalar(const std::string& key, std::string* why) const {
  const YamlNode* n = node(key);
  if (!n || n->isNull()) {
    *why = "is missing";
    return nullptr;
  }
  if (!n->isScalar()) {
    *why = "must be a single value, not a list or a map";
    return nullptr;
  }
  return n;
}

bool YamlParamSource::getDouble(const std::string& key, double* value, std::string* why) const {
  const YamlNode* n = scalar(key, why);
  if (!n) return false;
  double v = 0.0;
  if (!n->asDouble(&v) || !std::isfinite(v)) {
    *why = "must be a finite number, got '" + n->scalar() + "'";
    return false;
  }
  *value = v;
  return true;
}

bool YamlParamSource::getInt(const std::string& key, int* value, std::string* why) const {
  const YamlNode* n = scalar(key, why);
  if (!n) return false;
  // Integers only: "150" yes, "150.5" or "1e2" no (a typo in an integer parameter is an error).
  const std::string& s = n->scalar();
  const bool digits = !s.empty() && s.find_first_not_of("+-0123456789") == std::string::npos;
  int v = 0;
  if (!digits || !n->asInt(&v)) {
    *why = "must be an integer, got '" + s + "'";
    return false;
  }
  *value = v;
  return true;
}

bool YamlParamSource::getBool(const std::string& key, bool* value, std::string* why) const {
  const YamlNode* n = scalar(key, why);
  if (!n) return false;
  const std::string& s = n->scalar();
  if (s == "true" || s == "True" || s == "TRUE") {
    *value = true;
  } else if (s == "false" || s == "False" || s == "FALSE") {
    *value = false;
  } else {
    *why = "must be true or false, got '" + s + "'";
    return false;
  }
  return true;
}

bool YamlParamSource::getString(const std::string& key, std::string* value, std::string* why) const {
  const YamlNode* n = scalar(key, why);
  if (!n) return false;
  *value = n->scalar();
  return true;
}

bool YamlParamSource::getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const {
  const YamlNode* n = node(key);
  if (!n || n->isNull()) {
    *why = "is missing";
    return false;
  }
  // OpenCV-style matrices ({rows, cols, data: [...]}, EuRoC's T_BS) are read through their data.
  if (n->isMap() && n->find("data")) n = n->find("data");
  std::vector<double> v;
  if (!n->asFlatDoubles(&v)) {
    *why = "must be a list of numbers (or a list of rows)";
    return false;
  }
  for (double d : v)
    if (!std::isfinite(d)) {
      *why = "must contain finite numbers only";
      return false;
    }
  *value = std::move(v);
  return true;
}

}  // namespace mono_msckf

#include "mono_msckf/core/config/yaml_param_source.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace mono_msckf {

bool parseDoubleStrict(const std::string& s, double* value) {
  if (s.empty()) return false;
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  const double v = std::strtod(b, &e);
  if (e == b || *e != '\0' || errno == ERANGE) return false;
  *value = v;
  return true;
}

bool parseIntStrict(const std::string& s, int* value) {
  if (s.empty()) return false;
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  const long v = std::strtol(b, &e, 10);
  if (e == b || *e != '\0' || errno == ERANGE || v > std::numeric_limits<int>::max() ||
      v < std::numeric_limits<int>::min())
    return false;
  *value = static_cast<int>(v);
  return true;
}

bool parseBoolStrict(const std::string& s, bool* value) {
  if (s == "true" || s == "True" || s == "TRUE") {
    *value = true;
    return true;
  }
  if (s == "false" || s == "False" || s == "FALSE") {
    *value = false;
    return true;
  }
  return false;
}

bool YamlParamSource::fromFile(const std::string& path, YamlParamSource* out, std::string* error) {
  YamlNode root;
  if (!loadYamlFile(path, &root, error)) return false;
  *out = YamlParamSource(std::move(root), path);
  return true;
}

bool YamlParamSource::has(const std::string& key) const {
  const YamlNode* n = root_.find(key);
  return n && n->kind != YamlNode::Kind::kNull;
}

const YamlNode* YamlParamSource::scalarNode(const std::string& key, std::string* why) const {
  const YamlNode* n = root_.find(key);
  if (!n || n->kind == YamlNode::Kind::kNull) {
    *why = "is missing";
    return nullptr;
  }
  if (n->kind != YamlNode::Kind::kScalar) {
    *why = "must be a single value (line " + std::to_string(n->line) + ")";
    return nullptr;
  }
  return n;
}

bool YamlParamSource::getDouble(const std::string& key, double* value, std::string* why) const {
  const YamlNode* n = scalarNode(key, why);
  if (!n) return false;
  if (!parseDoubleStrict(n->scalar, value) || !std::isfinite(*value)) {
    *why = "must be a finite number, got '" + n->scalar + "' (line " + std::to_string(n->line) + ")";
    return false;
  }
  return true;
}

bool YamlParamSource::getInt(const std::string& key, int* value, std::string* why) const {
  const YamlNode* n = scalarNode(key, why);
  if (!n) return false;
  if (!parseIntStrict(n->scalar, value)) {
    *why = "must be an integer, got '" + n->scalar + "' (line " + std::to_string(n->line) + ")";
    return false;
  }
  return true;
}

bool YamlParamSource::getBool(const std::string& key, bool* value, std::string* why) const {
  const YamlNode* n = scalarNode(key, why);
  if (!n) return false;
  if (!parseBoolStrict(n->scalar, value)) {
    *why = "must be true or false, got '" + n->scalar + "' (line " + std::to_string(n->line) + ")";
    return false;
  }
  return true;
}

bool YamlParamSource::getString(const std::string& key, std::string* value, std::string* why) const {
  const YamlNode* n = scalarNode(key, why);
  if (!n) return false;
  *value = n->scalar;
  return true;
}

namespace {
bool flatten(const YamlNode& n, std::vector<double>* out, std::string* why) {
  for (const auto& item : n.items) {
    if (item.kind == YamlNode::Kind::kSequence) {
      if (!flatten(item, out, why)) return false;
      continue;
    }
    double v = 0.0;
    if (item.kind != YamlNode::Kind::kScalar || !parseDoubleStrict(item.scalar, &v) || !std::isfinite(v)) {
      *why = "must be a list of finite numbers, got '" + item.scalar + "' (line " + std::to_string(item.line) + ")";
      return false;
    }
    out->push_back(v);
  }
  return true;
}
}  // namespace

bool YamlParamSource::getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const {
  const YamlNode* n = root_.find(key);
  if (!n || n->kind == YamlNode::Kind::kNull) {
    *why = "is missing";
    return false;
  }
  const YamlNode* list = n;
  // OpenCV-style matrices (EuRoC T_BS: {rows, cols, data: [...]}) are read through their data.
  if (n->kind == YamlNode::Kind::kMap && n->child("data")) list = n->child("data");
  if (list->kind != YamlNode::Kind::kSequence) {
    *why = "must be a list of numbers (line " + std::to_string(n->line) + ")";
    return false;
  }
  std::vector<double> tmp;
  if (!flatten(*list, &tmp, why)) return false;
  *value = std::move(tmp);
  return true;
}

}  // namespace mono_msckf

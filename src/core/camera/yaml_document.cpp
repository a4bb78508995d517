#include "mono_msckf/core/camera/yaml_document.h"

#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace mono_msckf {

const YamlNode* YamlNode::find(const std::string& key) const {
  if (kind_ != Kind::kMap) return nullptr;
  for (const auto& e : entries_)
    if (e.first == key) return &e.second;
  return nullptr;
}

bool YamlNode::asDouble(double* out) const {
  if (kind_ != Kind::kScalar || scalar_.empty()) return false;
  const char* begin = scalar_.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0' || errno == ERANGE) return false;
  *out = v;
  return true;
}

bool YamlNode::asInt(int* out) const {
  double v = 0.0;
  if (!asDouble(&v) || v != static_cast<double>(static_cast<int>(v))) return false;
  *out = static_cast<int>(v);
  return true;
}

bool YamlNode::asDoubles(std::vector<double>* out) const {
  if (kind_ != Kind::kSequence) return false;
  std::vector<double> values;
  for (const auto& item : items_) {
    double v = 0.0;
    if (!item.asDouble(&v)) return false;
    values.push_back(v);
  }
  *out = values;
  return true;
}

bool YamlNode::asFlatDoubles(std::vector<double>* out) const {
  if (kind_ != Kind::kSequence) return false;
  std::vector<double> values;
  for (const auto& item : items_) {
    if (item.isSequence()) {
      std::vector<double> row;
      if (!item.asDoubles(&row)) return false;
      values.insert(values.end(), row.begin(), row.end());
    } else {
      double v = 0.0;
      if (!item.asDouble(&v)) return false;
      values.push_back(v);
    }
  }
  *out = values;
  return true;
}

YamlNode YamlNode::makeScalar(std::string s) {
  YamlNode n;
  n.kind_ = Kind::kScalar;
  n.scalar_ = std::move(s);
  return n;
}
YamlNode YamlNode::makeSequence() {
  YamlNode n;
  n.kind_ = Kind::kSequence;
  return n;
}
YamlNode YamlNode::makeMap() {
  YamlNode n;
  n.kind_ = Kind::kMap;
  return n;
}

namespace {

std::string lineOf(const YAML::Mark& m) { return "line " + std::to_string(m.line + 1); }

// yaml-cpp's tree into ours; false with *error on a repeated key.
bool convert(const YAML::Node& in, YamlNode* out, std::string* error) {
  switch (in.Type()) {
    case YAML::NodeType::Undefined:
    case YAML::NodeType::Null:
      *out = YamlNode();
      return true;
    case YAML::NodeType::Scalar:
      *out = YamlNode::makeScalar(in.Scalar());
      return true;
    case YAML::NodeType::Sequence: {
      *out = YamlNode::makeSequence();
      for (const YAML::Node& item : in) {
        YamlNode child;
        if (!convert(item, &child, error)) return false;
        out->push(std::move(child));
      }
      return true;
    }
    case YAML::NodeType::Map: {
      *out = YamlNode::makeMap();
      for (const auto& kv : in) {
        if (!kv.first.IsScalar()) {
          *error = lineOf(kv.first.Mark()) + ": a mapping key must be a plain value";
          return false;
        }
        const std::string key = kv.first.Scalar();
        if (out->find(key)) {
          *error = lineOf(kv.first.Mark()) + ": duplicate key '" + key + "'";
          return false;
        }
        YamlNode child;
        if (!convert(kv.second, &child, error)) return false;
        out->set(key, std::move(child));
      }
      return true;
    }
  }
  return false;
}

}  // namespace

bool parseYaml(const std::string& text, YamlNode* root, std::string* error) {
  std::string err;
  // "%YAML:1.0" (OpenCV's header, EuRoC's files) is not a YAML directive; blanked, the line numbers stay.
  std::string doc = text;
  if (doc.compare(0, 6, "%YAML:") == 0) doc.replace(0, doc.find('\n'), "");
  try {
    const YAML::Node node = YAML::Load(doc);
    if (!node.IsMap()) {
      err = "the document is not a mapping of keys to values";
    } else {
      YamlNode tree;
      if (convert(node, &tree, &err)) {
        *root = std::move(tree);
        return true;
      }
    }
  } catch (const YAML::Exception& e) {
    err = lineOf(e.mark) + ": " + e.msg;
  }
  if (error) *error = err;
  return false;
}

bool loadYamlFile(const std::string& path, YamlNode* root, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    if (error) *error = "cannot open " + path;
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  std::string err;
  if (!parseYaml(ss.str(), root, &err)) {
    if (error) *error = path + ": " + err;
    return false;
  }
  return true;
}

}  // namespace mono_msckf

#include "mono_msckf/core/camera/yaml_subset.h"

#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <sstream>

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

struct Line {
  int number = 0;   // 1-based, for messages
  int indent = 0;   // leading spaces
  std::string text; // without indentation, comment and trailing blanks
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return std::string();
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Removes a comment: '#' at the line start or after a blank, outside quotes.
std::string stripComment(const std::string& s) {
  char quote = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == 0 || s[i - 1] == ' ' || s[i - 1] == '\t')) {
      return s.substr(0, i);
    }
  }
  return s;
}

int bracketBalance(const std::string& s) {
  int depth = 0;
  char quote = 0;
  for (char c : s) {
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return depth;
}

std::string unquote(const std::string& s) {
  if (s.size() >= 2 && ((s.front() == '"' && s.back() == '"') || (s.front() == '\'' && s.back() == '\'')))
    return s.substr(1, s.size() - 2);
  return s;
}

class Parser {
 public:
  explicit Parser(std::vector<Line> lines) : lines_(std::move(lines)) {}

  bool parseDocument(YamlNode* root, std::string* error) {
    if (lines_.empty()) {
      *root = YamlNode::makeMap();
      return true;
    }
    std::size_t i = 0;
    if (!parseBlock(&i, lines_[0].indent, root)) {
      *error = error_;
      return false;
    }
    if (i != lines_.size()) {
      *error = "line " + std::to_string(lines_[i].number) + ": unexpected indentation";
      return false;
    }
    return true;
  }

 private:
  bool fail(const Line& l, const std::string& msg) {
    error_ = "line " + std::to_string(l.number) + ": " + msg;
    return false;
  }

  static bool isSeqItem(const std::string& t) { return t == "-" || (t.size() >= 2 && t[0] == '-' && t[1] == ' '); }

  // Parses the block (map or sequence) whose lines start at *i with exactly `indent` spaces.
  bool parseBlock(std::size_t* i, int indent, YamlNode* out) {
    if (isSeqItem(lines_[*i].text)) return parseSequence(i, indent, out);
    return parseMap(i, indent, out);
  }

  bool parseSequence(std::size_t* i, int indent, YamlNode* out) {
    *out = YamlNode::makeSequence();
    while (*i < lines_.size() && lines_[*i].indent == indent && isSeqItem(lines_[*i].text)) {
      const Line& l = lines_[*i];
      const std::string rest = trim(l.text.substr(1));
      ++*i;
      YamlNode item;
      if (rest.empty()) {
        if (*i < lines_.size() && lines_[*i].indent > indent) {
          if (!parseBlock(i, lines_[*i].indent, &item)) return false;
        }
      } else if (rest.find(": ") != std::string::npos && rest.front() != '[' && rest.front() != '"') {
        return fail(l, "mappings inside sequence items are not supported");
      } else if (!parseValue(l, rest, &item)) {
        return false;
      }
      out->push(std::move(item));
    }
    return true;
  }

  bool parseMap(std::size_t* i, int indent, YamlNode* out) {
    *out = YamlNode::makeMap();
    while (*i < lines_.size() && lines_[*i].indent == indent) {
      const Line& l = lines_[*i];
      if (isSeqItem(l.text)) return fail(l, "sequence item where a key was expected");
      std::size_t colon = std::string::npos;
      for (std::size_t k = 0; k < l.text.size(); ++k) {
        if (l.text[k] == ':' && (k + 1 == l.text.size() || l.text[k + 1] == ' ')) {
          colon = k;
          break;
        }
      }
      if (colon == std::string::npos) return fail(l, "expected 'key: value'");
      const std::string key = unquote(trim(l.text.substr(0, colon)));
      const std::string rest = trim(l.text.substr(colon + 1));
      ++*i;
      YamlNode value;
      if (rest.empty()) {
        // The value is the following block: deeper lines, or a sequence at the key's own indent
        // (Kalibr writes "T_cam_imu:\n- [..]").
        if (*i < lines_.size() &&
            (lines_[*i].indent > indent || (lines_[*i].indent == indent && isSeqItem(lines_[*i].text)))) {
          if (!parseBlock(i, lines_[*i].indent, &value)) return false;
        }
      } else if (!parseValue(l, rest, &value)) {
        return false;
      }
      if (out->find(key)) return fail(l, "duplicate key '" + key + "'");
      out->set(key, std::move(value));
    }
    return true;
  }

  // An inline value: flow sequence, empty flow map, or scalar.
  bool parseValue(const Line& l, const std::string& text, YamlNode* out) {
    if (!text.empty() && (text[0] == '&' || text[0] == '*' || text[0] == '|' || text[0] == '>'))
      return fail(l, "anchors, aliases and block scalars are not supported");
    if (!text.empty() && text.rfind("!!", 0) == 0) return fail(l, "tags are not supported");
    if (!text.empty() && text[0] == '[') {
      std::size_t pos = 0;
      if (!parseFlow(l, text, &pos, out)) return false;
      if (trim(text.substr(pos)).size() != 0) return fail(l, "text after a flow sequence");
      return true;
    }
    if (!text.empty() && text[0] == '{') {
      if (trim(text) == "{}") {
        *out = YamlNode::makeMap();
        return true;
      }
      return fail(l, "flow mappings are not supported");
    }
    *out = YamlNode::makeScalar(unquote(text));
    return true;
  }

  bool parseFlow(const Line& l, const std::string& s, std::size_t* pos, YamlNode* out) {
    // s[*pos] == '['
    *out = YamlNode::makeSequence();
    ++*pos;
    bool expect_item = true;
    while (*pos < s.size()) {
      const char c = s[*pos];
      if (c == ' ' || c == '\t') {
        ++*pos;
      } else if (c == ']') {
        ++*pos;
        return true;
      } else if (c == ',') {
        if (expect_item) return fail(l, "empty item in a flow sequence");
        expect_item = true;
        ++*pos;
      } else if (c == '[') {
        YamlNode child;
        if (!parseFlow(l, s, pos, &child)) return false;
        out->push(std::move(child));
        expect_item = false;
      } else if (c == '{') {
        return fail(l, "flow mappings are not supported");
      } else {
        std::size_t end = *pos;
        if (c == '"' || c == '\'') {
          end = s.find(c, *pos + 1);
          if (end == std::string::npos) return fail(l, "unterminated quote");
          ++end;
        } else {
          while (end < s.size() && s[end] != ',' && s[end] != ']') ++end;
        }
        out->push(YamlNode::makeScalar(unquote(trim(s.substr(*pos, end - *pos)))));
        *pos = end;
        expect_item = false;
      }
    }
    return fail(l, "unterminated flow sequence");
  }

  std::vector<Line> lines_;
  std::string error_;
};

}  // namespace

bool parseYamlSubset(const std::string& text, YamlNode* root, std::string* error) {
  std::vector<Line> lines;
  std::istringstream in(text);
  std::string raw;
  int number = 0;
  while (std::getline(in, raw)) {
    ++number;
    if (raw.find('\t') != std::string::npos && raw.find_first_not_of(" \t") != std::string::npos &&
        raw.find_first_not_of(' ') < raw.size() && raw[raw.find_first_not_of(' ')] == '\t') {
      if (error) *error = "line " + std::to_string(number) + ": tab indentation";
      return false;
    }
    std::string s = stripComment(raw);
    const std::string t = trim(s);
    if (t.empty() || t[0] == '%' || t == "---" || t == "...") continue;
    Line line;
    line.number = number;
    line.indent = static_cast<int>(s.find_first_not_of(' '));
    line.text = t;
    // A flow sequence spread over several lines becomes one logical line.
    while (bracketBalance(line.text) > 0 && std::getline(in, raw)) {
      ++number;
      line.text += " " + trim(stripComment(raw));
    }
    if (bracketBalance(line.text) != 0) {
      if (error) *error = "line " + std::to_string(line.number) + ": unbalanced brackets";
      return false;
    }
    lines.push_back(line);
  }
  std::string err;
  Parser parser(std::move(lines));
  if (!parser.parseDocument(root, &err)) {
    if (error) *error = err;
    return false;
  }
  return true;
}

bool loadYamlSubsetFile(const std::string& path, YamlNode* root, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    if (error) *error = "cannot open " + path;
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  std::string err;
  if (!parseYamlSubset(ss.str(), root, &err)) {
    if (error) *error = path + ": " + err;
    return false;
  }
  return true;
}

}  // namespace mono_msckf

#include "mono_msckf/core/config/yaml_node.h"

#include <fstream>
#include <sstream>

namespace mono_msckf {
namespace {

struct Line {
  int indent = 0;
  std::string text;  // without indentation and comment, right-trimmed
  int number = 0;    // 1-based
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Removes a trailing comment: '#' at the start or after whitespace, outside quotes.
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
    } else if (c == '[') {
      ++depth;
    } else if (c == ']') {
      --depth;
    }
  }
  return depth;
}

std::string unquote(const std::string& s) {
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front())
    return s.substr(1, s.size() - 2);
  return s;
}

class Parser {
 public:
  explicit Parser(std::vector<Line> lines) : lines_(std::move(lines)) {}

  bool parseDocument(YamlNode* root, std::string* error) {
    if (lines_.empty()) {
      root->kind = YamlNode::Kind::kMap;
      return true;
    }
    std::size_t i = 0;
    if (!parseBlock(&i, lines_[0].indent, root)) {
      *error = error_;
      return false;
    }
    if (i < lines_.size()) {
      *error = "line " + std::to_string(lines_[i].number) + ": unexpected indentation";
      return false;
    }
    return true;
  }

 private:
  bool fail(int line, const std::string& why) {
    error_ = "line " + std::to_string(line) + ": " + why;
    return false;
  }

  static bool isSeqItem(const std::string& t) { return t == "-" || t.rfind("- ", 0) == 0; }

  // Splits "key: value" / "key:"; false if the text is not a mapping entry.
  static bool splitKey(const std::string& t, std::string* key, std::string* rest) {
    if (t.empty() || t[0] == '[' || t[0] == '{') return false;
    char quote = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      const char c = t[i];
      if (quote) {
        if (c == quote) quote = 0;
        continue;
      }
      if (c == '"' || c == '\'') {
        if (i == 0) quote = c;
        continue;
      }
      if (c == ':' && (i + 1 == t.size() || t[i + 1] == ' ' || t[i + 1] == '\t')) {
        *key = unquote(trim(t.substr(0, i)));
        *rest = trim(t.substr(i + 1));
        return true;
      }
    }
    return false;
  }

  // Parses the block starting at line *i with the given indentation (a map or a sequence).
  bool parseBlock(std::size_t* i, int indent, YamlNode* out) {
    out->line = lines_[*i].number;
    if (isSeqItem(lines_[*i].text)) return parseSequence(i, indent, out);
    return parseMap(i, indent, out);
  }

  bool parseSequence(std::size_t* i, int indent, YamlNode* out) {
    out->kind = YamlNode::Kind::kSequence;
    while (*i < lines_.size() && lines_[*i].indent == indent && isSeqItem(lines_[*i].text)) {
      const Line& l = lines_[*i];
      const std::string rest = trim(l.text.substr(1));
      YamlNode item;
      item.line = l.number;
      std::string key, value;
      if (rest.empty()) {
        ++*i;
        if (*i < lines_.size() && lines_[*i].indent > indent) {
          if (!parseBlock(i, lines_[*i].indent, &item)) return false;
        }
      } else if (splitKey(rest, &key, &value)) {
        // "- key: value" starts a map whose later keys are indented to the key's column.
        const int item_indent = indent + static_cast<int>(l.text.size() - rest.size());
        lines_[*i] = Line{item_indent, rest, l.number};
        if (!parseMap(i, item_indent, &item)) return false;
      } else {
        if (!parseInline(rest, l.number, &item)) return false;
        ++*i;
      }
      out->items.push_back(std::move(item));
    }
    return true;
  }

  bool parseMap(std::size_t* i, int indent, YamlNode* out) {
    out->kind = YamlNode::Kind::kMap;
    while (*i < lines_.size() && lines_[*i].indent == indent) {
      const Line l = lines_[*i];
      if (isSeqItem(l.text)) return fail(l.number, "a list item where a 'key: value' was expected");
      std::string key, rest;
      if (!splitKey(l.text, &key, &rest)) return fail(l.number, "expected 'key: value', got '" + l.text + "'");
      if (out->child(key)) return fail(l.number, "duplicate key '" + key + "'");
      YamlNode value;
      value.line = l.number;
      ++*i;
      if (rest.empty()) {
        // Nested block: deeper indentation, or a sequence at the same indentation (Kalibr style).
        if (*i < lines_.size() &&
            (lines_[*i].indent > indent || (lines_[*i].indent == indent && isSeqItem(lines_[*i].text)))) {
          if (!parseBlock(i, lines_[*i].indent, &value)) return false;
        }
      } else {
        if (!parseInline(rest, l.number, &value)) return false;
      }
      out->fields.emplace_back(key, std::move(value));
    }
    if (*i < lines_.size() && lines_[*i].indent > indent)
      return fail(lines_[*i].number, "unexpected indentation");
    return true;
  }

  // A scalar or a flow sequence on one (joined) line.
  bool parseInline(const std::string& text, int line, YamlNode* out) {
    out->line = line;
    if (text[0] == '{') return fail(line, "flow maps ({...}) are not supported");
    if (text[0] == '&' || text[0] == '*' || text[0] == '!' || text[0] == '|' || text[0] == '>')
      return fail(line, "anchors, tags and block strings are not supported");
    if (text[0] != '[') {
      if (text == "~" || text == "null") {
        out->kind = YamlNode::Kind::kNull;
      } else {
        out->kind = YamlNode::Kind::kScalar;
        out->scalar = unquote(text);
      }
      return true;
    }
    std::size_t pos = 0;
    if (!parseFlow(text, &pos, line, out)) return false;
    if (!trim(text.substr(pos)).empty()) return fail(line, "text after the closing ']'");
    return true;
  }

  bool parseFlow(const std::string& t, std::size_t* pos, int line, YamlNode* out) {
    out->kind = YamlNode::Kind::kSequence;
    out->line = line;
    ++*pos;  // '['
    std::string token;
    bool have_token = false;
    auto flush = [&]() {
      const std::string s = trim(token);
      if (!s.empty()) {
        YamlNode item;
        item.kind = YamlNode::Kind::kScalar;
        item.scalar = unquote(s);
        item.line = line;
        out->items.push_back(item);
      }
      token.clear();
      have_token = false;
    };
    while (*pos < t.size()) {
      const char c = t[*pos];
      if (c == '[') {
        YamlNode sub;
        if (!parseFlow(t, pos, line, &sub)) return false;
        out->items.push_back(std::move(sub));
        continue;
      }
      if (c == ']') {
        if (have_token) flush();
        ++*pos;
        return true;
      }
      if (c == ',') {
        flush();
      } else {
        token += c;
        if (c != ' ') have_token = true;
      }
      ++*pos;
    }
    return fail(line, "unclosed '['");
  }

  std::vector<Line> lines_;
  std::string error_;
};

}  // namespace

const YamlNode* YamlNode::child(const std::string& name) const {
  if (kind != Kind::kMap) return nullptr;
  for (const auto& f : fields)
    if (f.first == name) return &f.second;
  return nullptr;
}

const YamlNode* YamlNode::find(const std::string& path) const {
  const YamlNode* node = this;
  std::size_t start = 0;
  while (node && start <= path.size()) {
    const auto slash = path.find('/', start);
    const std::string part = path.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
    if (!part.empty()) node = node->child(part);
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return node;
}

bool parseYaml(const std::string& text, YamlNode* root, std::string* error) {
  std::vector<Line> lines;
  std::istringstream in(text);
  std::string raw;
  int number = 0;
  while (std::getline(in, raw)) {
    ++number;
    if (raw.find('\t') != std::string::npos && raw.find_first_not_of(" \t") != std::string::npos &&
        raw.find_first_not_of(" \t") > raw.find('\t')) {
      *error = "line " + std::to_string(number) + ": tab in indentation";
      return false;
    }
    const std::string body = stripComment(raw);
    const std::string t = trim(body);
    if (t.empty() || t[0] == '%' || t == "---" || t == "...") continue;
    Line l{static_cast<int>(body.find_first_not_of(' ')), t, number};
    // A flow sequence continued on the next lines (EuRoC's T_BS data): join until balanced.
    while (bracketBalance(l.text) > 0 && std::getline(in, raw)) {
      ++number;
      l.text += " " + trim(stripComment(raw));
    }
    if (bracketBalance(l.text) != 0) {
      *error = "line " + std::to_string(l.number) + ": unbalanced '[' ']'";
      return false;
    }
    lines.push_back(l);
  }
  *root = YamlNode();
  Parser parser(std::move(lines));
  return parser.parseDocument(root, error);
}

bool loadYamlFile(const std::string& path, YamlNode* root, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    *error = "cannot open '" + path + "'";
    return false;
  }
  std::stringstream ss;
  ss << f.rdbuf();
  std::string why;
  if (!parseYaml(ss.str(), root, &why)) {
    *error = path + ": " + why;
    return false;
  }
  return true;
}

}  // namespace mono_msckf

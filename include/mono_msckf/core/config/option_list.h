// OptionList<T>: every configurable field of an options struct declared once, with its key, check,
// unit and meaning. Reading (ParamReader), validation (every bad value reported, not only the
// first), the start-up print and the documented defaults (docs/parameters.md) all come from it, so
// a new option is one line beside its struct and cannot be read without being checked or documented.
//
// The default of an option is the struct's own initializer: the list never repeats it.
// Keys are relative to the list; nest() adds a sub-component's list under a key prefix
// ("zupt_", "detector/"), so a parent's list is flat and says every key it reads.
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <ostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "mono_msckf/core/config/param_source.h"

namespace mono_msckf {

// A rule on one value: `rule` is what a valid value is, as printed after "must be" ("> 0",
// "in [0, 1]"); `ok` tests a value. Non-finite doubles never pass a numeric rule.
template <typename V>
struct OptionCheck {
  std::string rule;  // "" = any value of the type
  std::function<bool(const V&)> ok;
};

namespace checks {

template <typename V>
std::string num(V v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
template <typename V>
bool finite(const V& v) {
  return std::isfinite(static_cast<double>(v));
}

template <typename V>
OptionCheck<V> any() {
  return {"", [](const V&) { return true; }};
}
template <typename V>
OptionCheck<V> positive() {
  return {"> 0", [](const V& v) { return finite(v) && v > V(0); }};
}
template <typename V>
OptionCheck<V> atLeast(V lo) {
  return {">= " + num(lo), [lo](const V& v) { return finite(v) && v >= lo; }};
}
// Closed interval [lo, hi].
template <typename V>
OptionCheck<V> within(V lo, V hi) {
  return {"in [" + num(lo) + ", " + num(hi) + "]", [lo, hi](const V& v) { return finite(v) && v >= lo && v <= hi; }};
}
// Any mix of open and closed ends: "(0, 1)", "(0, 1]", "[0, 10)".
inline OptionCheck<double> interval(double lo, bool lo_open, double hi, bool hi_open) {
  const std::string rule = std::string("in ") + (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_open ? ")" : "]");
  return {rule, [=](const double& v) {
            return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
          }};
}
inline OptionCheck<std::string> nonEmpty() {
  return {"non-empty", [](const std::string& s) { return !s.empty(); }};
}

}  // namespace checks

template <typename T>
struct OptionEntry {
  std::string key;      // relative to the list
  std::string type;     // "double", "int", "bool", "string", "a | b | c" for an enum
  std::string unit;     // "m/s", "px", "count", "" for none
  std::string rule;     // valid values, as after "must be"; "" = any
  std::string comment;  // what it means and why the default
  std::function<void(ParamReader*, const std::string& full_key, T*)> read;
  std::function<bool(const T&)> ok;
  std::function<std::string(const T&)> format;  // the value as written in YAML
};

namespace option_detail {

template <typename V>
std::string typeName() {
  if (std::is_same<V, bool>::value) return "bool";
  if (std::is_same<V, std::string>::value) return "string";
  if (std::is_floating_point<V>::value) return "double";
  return "int";
}

inline std::string format(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  std::string s = os.str();
  if (!std::isfinite(v) || s.find('.') != std::string::npos) return s;
  // A double is written as one ("20.0", "1.0e-05"): YAML 1.1 parsers read "1e-05" as a string.
  const auto e = s.find('e');
  s.insert(e == std::string::npos ? s.size() : e, ".0");
  return s;
}
inline std::string format(bool v) { return v ? "true" : "false"; }
inline std::string format(const std::string& v) { return v.empty() ? "\"\"" : v; }
template <typename V>
typename std::enable_if<std::is_integral<V>::value, std::string>::type format(V v) {
  return std::to_string(v);
}

// Signed int, bool, double and string are read as they are; unsigned counts through int (>= 0).
template <typename V>
typename std::enable_if<!std::is_unsigned<V>::value || std::is_same<V, bool>::value>::type read(
    ParamReader* r, const std::string& key, V* v) {
  r->optional(key, v);
}
template <typename V>
typename std::enable_if<std::is_unsigned<V>::value && !std::is_same<V, bool>::value>::type read(
    ParamReader* r, const std::string& key, V* v) {
  int i = static_cast<int>(*v);
  if (!r->optional(key, &i)) return;
  if (i < 0) {
    r->fail(key, "must be >= 0");
    return;
  }
  *v = static_cast<V>(i);
}

}  // namespace option_detail

// Keys under `section` in the reader's source that no list knows: each is an error naming it (and the
// closest known key), so that a misspelt key never silently leaves its default in place.
void failUnknownKeys(ParamReader* r, const std::string& section, const std::vector<std::string>& known_keys);

template <typename T>
class OptionList {
 public:
  using Entry = OptionEntry<T>;
  // A rule across fields: empty when it holds, else a message naming the keys (relative).
  using CrossRule = std::function<std::string(const T&)>;
  struct Rule {
    std::string what;  // the rule as documented, keys relative ("min_window_s <= window_s")
    CrossRule check;
  };

  template <typename V>
  OptionList& add(std::string key, V T::*field, OptionCheck<V> check, std::string unit, std::string comment) {
    return addComputed<V>(
        std::move(key), [field](const T& o) { return o.*field; }, [field](T* o, const V& v) { o->*field = v; },
        std::move(check), std::move(unit), std::move(comment));
  }

  // A value that is stored differently from how it is configured (e.g. gravity's magnitude).
  template <typename V>
  OptionList& addComputed(std::string key, std::function<V(const T&)> get, std::function<void(T*, const V&)> set,
                          OptionCheck<V> check, std::string unit, std::string comment) {
    Entry e;
    e.key = std::move(key);
    e.type = option_detail::typeName<V>();
    e.unit = std::move(unit);
    e.rule = check.rule;
    e.comment = std::move(comment);
    e.read = [get, set](ParamReader* r, const std::string& k, T* o) {
      V v = get(*o);
      option_detail::read(r, k, &v);
      set(o, v);
    };
    auto ok = check.ok;
    e.ok = [get, ok](const T& o) { return ok(get(o)); };
    e.format = [get](const T& o) { return option_detail::format(get(o)); };
    entries_.push_back(std::move(e));
    return *this;
  }

  // An enum given by name; an unknown name is an error that lists the valid ones.
  template <typename E>
  OptionList& addEnum(std::string key, E T::*field, std::vector<std::pair<std::string, E>> names,
                      std::string comment) {
    Entry e;
    e.key = std::move(key);
    for (const auto& n : names) e.type += (e.type.empty() ? "" : " | ") + n.first;
    e.comment = std::move(comment);
    e.read = [field, names](ParamReader* r, const std::string& k, T* o) {
      std::string s;
      if (!r->has(k) || !r->optional(k, &s)) return;
      for (const auto& n : names)
        if (n.first == s) {
          o->*field = n.second;
          return;
        }
      std::string valid;
      for (const auto& n : names) valid += (valid.empty() ? "" : ", ") + n.first;
      r->fail(k, "must be one of " + valid + ", got '" + s + "'");
    };
    e.ok = [field, names](const T& o) {
      for (const auto& n : names)
        if (n.second == o.*field) return true;
      return false;
    };
    e.format = [field, names](const T& o) {
      for (const auto& n : names)
        if (n.second == o.*field) return n.first;
      return std::string("?");
    };
    entries_.push_back(std::move(e));
    return *this;
  }

  // Every entry and rule of a sub-component's list, under key_prefix.
  template <typename U>
  OptionList& nest(const std::string& key_prefix, U T::*field, const OptionList<U>& sub) {
    for (const auto& s : sub.entries()) {
      Entry e;
      e.key = key_prefix + s.key;
      e.type = s.type;
      e.unit = s.unit;
      e.rule = s.rule;
      e.comment = s.comment;
      auto read = s.read;
      auto ok = s.ok;
      auto format = s.format;
      e.read = [field, read](ParamReader* r, const std::string& k, T* o) { read(r, k, &(o->*field)); };
      e.ok = [field, ok](const T& o) { return ok(o.*field); };
      e.format = [field, format](const T& o) { return format(o.*field); };
      entries_.push_back(std::move(e));
    }
    for (const auto& rule : sub.rules()) {
      auto check = rule.check;
      rules_.push_back({key_prefix.empty() ? rule.what : "(" + key_prefix + ") " + rule.what,
                        [field, check, key_prefix](const T& o) {
                          const std::string m = check(o.*field);
                          return m.empty() ? m : key_prefix + m;
                        }});
    }
    return *this;
  }

  // A cross-field rule; its message starts with the (relative) key it blames.
  OptionList& rule(std::string what, CrossRule r) {
    rules_.push_back({std::move(what), std::move(r)});
    return *this;
  }

  // Reads every key present under section ("estimator"); absent keys keep *out's values, and a
  // key the list does not know is an error (a misspelt key must not leave its default in place).
  void read(ParamReader* r, const std::string& section, T* out) const {
    for (const auto& e : entries_) e.read(r, section + "/" + e.key, out);
    failUnknownKeys(r, section, keys());
  }

  // Every value that breaks its check or a rule, one message each ("max_clones must be >= 3").
  std::vector<std::string> errors(const T& o, const std::string& prefix = "") const {
    std::vector<std::string> out;
    for (const auto& e : entries_)
      if (!e.ok(o)) out.push_back(prefix + e.key + " must be " + (e.rule.empty() ? "one of " + e.type : e.rule) +
                                  ", got " + e.format(o));
    for (const auto& rule : rules_) {
      const std::string m = rule.check(o);
      if (!m.empty()) out.push_back(prefix + m);
    }
    return out;
  }
  // errors() as one text, one message per line; empty when valid.
  std::string errorText(const T& o, const std::string& prefix = "") const {
    std::string s;
    for (const auto& m : errors(o, prefix)) s += (s.empty() ? "" : "\n") + m;
    return s;
  }

  // One "key: value" line per option, indented.
  void print(std::ostream& os, const T& o, const std::string& indent = "  ") const {
    for (const auto& e : entries_) os << indent << e.key << ": " << e.format(o) << "\n";
  }

  std::vector<std::string> keys() const {
    std::vector<std::string> k;
    for (const auto& e : entries_) k.push_back(e.key);
    return k;
  }
  const std::vector<Entry>& entries() const { return entries_; }
  const std::vector<Rule>& rules() const { return rules_; }

 private:
  std::vector<Entry> entries_;
  std::vector<Rule> rules_;
};


// The reference of a section ("estimator") as a Markdown table: key, default (from `defaults`), unit,
// valid values, meaning. docs/parameters.md is this output (scripts/offline --print-parameters).
template <typename T>
void writeMarkdown(std::ostream& os, const std::string& section, const OptionList<T>& list, const T& defaults) {
  auto cell = [](std::string s) {
    for (std::size_t i = s.find('|'); i != std::string::npos; i = s.find('|', i + 2)) s.insert(i, "\\");
    return s;
  };
  os << "| key | default | unit | valid | meaning |\n|---|---|---|---|---|\n";
  for (const auto& e : list.entries())
    os << "| `" << section << "/" << e.key << "` | `" << e.format(defaults) << "` | " << cell(e.unit) << " | "
       << cell(e.rule.empty() ? e.type : e.rule) << " | " << cell(e.comment) << " |\n";
  if (list.rules().empty()) return;
  os << "\nAnd across keys (under " << section << "/):\n";
  for (const auto& r : list.rules()) os << "- " << r.what << "\n";
}

// The section as a YAML block with every value and its meaning, to start a config from.
template <typename T>
void writeYaml(std::ostream& os, const std::string& section, const OptionList<T>& list, const T& defaults) {
  os << section << ":\n";
  std::vector<std::string> open;  // the nested maps of the previous key
  for (const auto& e : list.entries()) {
    std::vector<std::string> path;
    std::size_t start = 0;
    for (std::size_t slash; (slash = e.key.find('/', start)) != std::string::npos; start = slash + 1)
      path.push_back(e.key.substr(start, slash - start));
    std::size_t common = 0;
    while (common < open.size() && common < path.size() && open[common] == path[common]) ++common;
    for (std::size_t i = common; i < path.size(); ++i) os << std::string(2 * (i + 1), ' ') << path[i] << ":\n";
    open = path;
    std::string line = std::string(2 * (path.size() + 1), ' ') + e.key.substr(start) + ": " + e.format(defaults);
    if (line.size() < 44) line.resize(44, ' ');
    os << line << " # " << e.comment << (e.unit.empty() ? "" : " [" + e.unit + "]") << "\n";
  }
}

}  // namespace mono_msckf

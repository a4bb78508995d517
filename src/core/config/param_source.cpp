#include "mono_msckf/core/config/param_source.h"

#include <algorithm>
#include <sstream>

namespace mono_msckf {
namespace {

// One overload per type so that ParamReader::read can stay a single template.
bool get(const ParamSource& s, const std::string& k, double* v, std::string* why) { return s.getDouble(k, v, why); }
bool get(const ParamSource& s, const std::string& k, int* v, std::string* why) { return s.getInt(k, v, why); }
bool get(const ParamSource& s, const std::string& k, bool* v, std::string* why) { return s.getBool(k, v, why); }
bool get(const ParamSource& s, const std::string& k, std::string* v, std::string* why) { return s.getString(k, v, why); }
bool get(const ParamSource& s, const std::string& k, std::vector<double>* v, std::string* why) {
  return s.getDoubleList(k, v, why);
}

}  // namespace

template <typename T>
bool ParamReader::read(const std::string& key, T* value, bool is_required) {
  const std::string k = full(key);
  if (!source_.has(k)) {
    if (is_required) fail(key, "is missing");
    return false;
  }
  T tmp = *value;
  std::string why;
  if (!get(source_, k, &tmp, &why)) {
    fail(key, why.empty() ? "has an invalid value" : why);
    return false;
  }
  *value = tmp;
  return true;
}

bool ParamReader::required(const std::string& key, double* value) { return read(key, value, true); }
bool ParamReader::required(const std::string& key, int* value) { return read(key, value, true); }
bool ParamReader::required(const std::string& key, bool* value) { return read(key, value, true); }
bool ParamReader::required(const std::string& key, std::string* value) { return read(key, value, true); }
bool ParamReader::required(const std::string& key, std::vector<double>* value) { return read(key, value, true); }

bool ParamReader::requiredList(const std::string& key, std::size_t expected_size, std::vector<double>* value) {
  std::vector<double> tmp;
  if (!read(key, &tmp, true)) return false;
  if (tmp.size() != expected_size) {
    std::ostringstream os;
    os << "must have " << expected_size << " numbers, has " << tmp.size();
    fail(key, os.str());
    return false;
  }
  *value = tmp;
  return true;
}

bool ParamReader::optional(const std::string& key, double* value) { return read(key, value, false); }
bool ParamReader::optional(const std::string& key, int* value) { return read(key, value, false); }
bool ParamReader::optional(const std::string& key, bool* value) { return read(key, value, false); }
bool ParamReader::optional(const std::string& key, std::string* value) { return read(key, value, false); }

void ParamReader::fail(const std::string& key, const std::string& message) {
  errors_.push_back("parameter '" + full(key) + "' " + message + " (in " + source_.describe() + ")");
}

std::vector<std::string> ParamReader::keysUnder(const std::string& prefix) const {
  std::vector<std::string> keys = source_.keysUnder(full(prefix));
  if (!prefix_.empty())
    for (auto& k : keys) k = k.substr(std::min(k.size(), prefix_.size() + 1));
  return keys;
}

void ParamReader::failRaw(const std::string& message) { errors_.push_back(message); }

std::string ParamReader::errorText() const {
  std::string out;
  for (const auto& e : errors_) {
    if (!out.empty()) out += "\n";
    out += e;
  }
  return out;
}

}  // namespace mono_msckf

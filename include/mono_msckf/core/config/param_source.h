// ParamSource: typed parameters by key, independent of where they come from (a YAML file for the
// offline runner, the ROS parameter server for the nodelets), so both read the configuration with the
// same code and the same messages.
//
// Keys are '/'-separated paths relative to the source's root, e.g. "frontend/max_features".
// ParamReader adds "required" semantics on top: every read of a missing or mistyped key records a
// message that names the key, and ok()/errors() tell the caller whether to run at all.
#pragma once

#include <string>
#include <vector>

namespace mono_msckf {

class ParamSource {
 public:
  virtual ~ParamSource() = default;

  virtual bool has(const std::string& key) const = 0;
  // Each getter returns false when the key is missing or has the wrong type, and then says why
  // (without the key: the caller adds it). Integers are accepted where a double is asked for.
  virtual bool getDouble(const std::string& key, double* value, std::string* why) const = 0;
  virtual bool getInt(const std::string& key, int* value, std::string* why) const = 0;
  virtual bool getBool(const std::string& key, bool* value, std::string* why) const = 0;
  virtual bool getString(const std::string& key, std::string* value, std::string* why) const = 0;
  // A list of numbers; nested lists (a 4x4 matrix written as 4 rows) are flattened row by row.
  virtual bool getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const = 0;
  // Where the values come from, for messages: "config/euroc.yaml", "ROS parameters under /msckf".
  virtual std::string describe() const = 0;
  // Every leaf key under prefix ("estimator"), as full keys ("estimator/max_clones"); a source that
  // cannot list its keys returns none (then unknown keys go unreported).
  virtual std::vector<std::string> keysUnder(const std::string& prefix) const {
    (void)prefix;
    return {};
  }
};

// Collects the errors of many reads so that one start-up reports every bad parameter at once.
class ParamReader {
 public:
  explicit ParamReader(const ParamSource& source, std::string prefix = "")
      : source_(source), prefix_(std::move(prefix)) {}

  // Required reads: a missing or mistyped key is an error; *value is left untouched then.
  bool required(const std::string& key, double* value);
  bool required(const std::string& key, int* value);
  bool required(const std::string& key, bool* value);
  bool required(const std::string& key, std::string* value);
  bool required(const std::string& key, std::vector<double>* value);
  // Required list with a fixed length (e.g. 4 intrinsics, 16 entries of a 4x4 matrix).
  bool requiredList(const std::string& key, std::size_t expected_size, std::vector<double>* value);

  // Optional reads: a missing key keeps the default (*value as passed in); a present key of the
  // wrong type is still an error.
  bool optional(const std::string& key, double* value);
  bool optional(const std::string& key, int* value);
  bool optional(const std::string& key, bool* value);
  bool optional(const std::string& key, std::string* value);

  bool has(const std::string& key) const { return source_.has(full(key)); }
  // The source's leaf keys under prefix, relative to this reader's own prefix.
  std::vector<std::string> keysUnder(const std::string& prefix) const;
  // Records an error about a key (e.g. a value out of range found by the caller).
  void fail(const std::string& key, const std::string& message);
  // Records an error that already names its parameter (e.g. an options struct's validate()).
  void failRaw(const std::string& message);

  bool ok() const { return errors_.empty(); }
  const std::vector<std::string>& errors() const { return errors_; }
  // All errors, one per line.
  std::string errorText() const;
  std::string full(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "/" + key; }
  const ParamSource& source() const { return source_; }

 private:
  template <typename T>
  bool read(const std::string& key, T* value, bool is_required);

  const ParamSource& source_;
  std::string prefix_;
  std::vector<std::string> errors_;
};

}  // namespace mono_msckf

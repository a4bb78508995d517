#include "support/shared_data.h"

#include <cstdlib>
#include <fstream>

namespace mono_msckf {
namespace test {

std::string sharedDataDir() {
  const char* env = std::getenv("MONO_MSCKF_SHARED_DATA_DIR");
  if (env != nullptr && *env != '\0') return env;
  return MONO_MSCKF_SHARED_DATA_DIR;
}

bool runningInCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

const std::vector<std::string>& eurocV101Files() {
  static const std::vector<std::string> files = {
      "euroc/V1_01_easy_first5s/mav0/cam0/data.csv", "euroc/V1_01_easy_first5s/mav0/cam0/sensor.yaml",
      "euroc/V1_01_easy_first5s/mav0/imu0/data.csv", "euroc/V1_01_easy_first5s/mav0/imu0/sensor.yaml"};
  return files;
}

std::string missingSharedData(const std::vector<std::string>& rel_paths) {
  std::string missing;
  for (const std::string& rel : rel_paths) {
    const std::string path = sharedDataDir() + "/" + rel;
    if (!std::ifstream(path).good()) missing += (missing.empty() ? "" : ", ") + path;
  }
  return missing.empty() ? "" : "shared test data missing: " + missing;
}

}  // namespace test
}  // namespace mono_msckf

// Configuration: the values that reach the front-end and the filter are the values in the file, every
// missing or invalid parameter is reported by name, and an ASL folder's own calibration wins.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "mono_msckf/core/camera/calibration.h"
#include "mono_msckf/core/config/pipeline_config.h"
#include "mono_msckf/core/config/override_param_source.h"
#include "mono_msckf/core/config/yaml_param_source.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {
const std::string kConfig = std::string(MONO_MSCKF_SOURCE_DIR) + "/config/euroc.yaml";
std::string aslDir() { return test::sharedDataDir() + "/euroc/V1_01_easy_first5s"; }

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Reads a config from text (as the offline runner reads the file), with "section/key=value"
// overrides on top (as --set), and returns the error text.
std::string errorsOf(const std::string& text, PipelineConfig* cfg = nullptr,
                     const std::vector<std::string>& overrides = {}) {
  YamlParamSource file;
  std::string err;
  if (!YamlParamSource::fromText(text, "test.yaml", &file, &err)) return "parse: " + err;
  OverrideParamSource src(file);
  for (const auto& o : overrides)
    if (!src.set(o, &err)) return "override: " + err;
  ParamReader reader(src);
  PipelineConfig local;
  PipelineConfig* c = cfg ? cfg : &local;
  readPipelineConfig(&reader, std::string(MONO_MSCKF_SOURCE_DIR) + "/config", c);
  if (!reader.ok()) return reader.errorText();
  return c->finalizeAndValidate();
}

// Every "key: value" leaf of the config with its full '/' path and its line index.
std::vector<std::pair<std::string, std::size_t>> leafKeys(const std::string& text) {
  std::vector<std::pair<std::string, std::size_t>> out;
  std::vector<std::pair<int, std::string>> stack;  // (indent, key)
  std::istringstream in(text);
  std::string line;
  std::size_t index = 0;
  const std::regex entry(R"(^( *)([A-Za-z0-9_]+):(.*)$)");
  for (; std::getline(in, line); ++index) {
    std::smatch m;
    if (!std::regex_match(line, m, entry)) continue;
    const int indent = static_cast<int>(m[1].length());
    while (!stack.empty() && stack.back().first >= indent) stack.pop_back();
    std::string path;
    for (const auto& s : stack) path += s.second + "/";
    path += m[2].str();
    std::string rest = m[3].str();
    rest = rest.substr(0, rest.find('#'));
    if (rest.find_first_not_of(' ') == std::string::npos) {
      stack.emplace_back(indent, m[2].str());
    } else {
      out.emplace_back(path, index);
    }
  }
  return out;
}

std::string withoutLine(const std::string& text, std::size_t index, std::size_t count = 1) {
  std::istringstream in(text);
  std::string line, out;
  for (std::size_t i = 0; std::getline(in, line); ++i)
    if (i < index || i >= index + count) out += line + "\n";
  return out;
}

std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  std::string out = text;
  out.replace(pos, from.size(), to);
  return out;
}
}  // namespace

TEST(YamlParamSource, TypedGettersAndStrictness) {
  YamlParamSource src;
  std::string err;
  ASSERT_TRUE(YamlParamSource::fromText(
      "a:\n  n: 150\n  x: 1.5e-3\n  f: 2.5\n  b: true\n  s: \"hello\"\n  l: [1, 2, 3]\n"
      "  m:\n  - [1, 0]\n  - [0, 1]\n  cv:\n    rows: 1\n    cols: 2\n    data: [4, 5]\n",
      "t.yaml", &src, &err))
      << err;
  int n = 0;
  double x = 0;
  bool b = false;
  std::string s, why;
  std::vector<double> l;
  ASSERT_TRUE(src.getInt("a/n", &n, &why));
  EXPECT_EQ(n, 150);
  ASSERT_TRUE(src.getDouble("a/x", &x, &why));
  EXPECT_DOUBLE_EQ(x, 1.5e-3);
  ASSERT_TRUE(src.getDouble("a/n", &x, &why));  // an integer is a valid double
  EXPECT_FALSE(src.getInt("a/f", &n, &why));     // 2.5 is not an integer
  EXPECT_FALSE(src.getInt("a/x", &n, &why));
  ASSERT_TRUE(src.getBool("a/b", &b, &why));
  EXPECT_TRUE(b);
  EXPECT_FALSE(src.getBool("a/n", &b, &why));
  ASSERT_TRUE(src.getString("a/s", &s, &why));
  EXPECT_EQ(s, "hello");
  ASSERT_TRUE(src.getDoubleList("a/l", &l, &why));
  EXPECT_EQ(l, (std::vector<double>{1, 2, 3}));
  ASSERT_TRUE(src.getDoubleList("a/m", &l, &why));
  EXPECT_EQ(l, (std::vector<double>{1, 0, 0, 1}));
  ASSERT_TRUE(src.getDoubleList("a/cv", &l, &why));
  EXPECT_EQ(l, (std::vector<double>{4, 5}));
  EXPECT_FALSE(src.getDouble("a/l", &x, &why));
  EXPECT_FALSE(src.has("a/zzz"));
  EXPECT_FALSE(src.has("b/n"));
}

TEST(ParamReader, ReportsEveryBadKeyByName) {
  YamlParamSource src;
  std::string err;
  ASSERT_TRUE(YamlParamSource::fromText("a:\n  x: 1.5\n  n: abc\n", "t.yaml", &src, &err));
  ParamReader r(src);
  double x = 0, missing = 7;
  int n = 3;
  EXPECT_TRUE(r.required("a/x", &x));
  EXPECT_FALSE(r.required("a/n", &n));
  EXPECT_FALSE(r.required("a/y", &missing));
  EXPECT_EQ(n, 3);  // untouched on error
  EXPECT_EQ(missing, 7);
  double opt = 2.0;
  EXPECT_FALSE(r.optional("a/z", &opt));
  EXPECT_EQ(opt, 2.0);
  ASSERT_EQ(r.errors().size(), 2u) << r.errorText();
  EXPECT_NE(r.errors()[0].find("'a/n'"), std::string::npos);
  EXPECT_NE(r.errors()[1].find("'a/y' is missing"), std::string::npos);
  std::printf("example messages:\n%s\n", r.errorText().c_str());
}

TEST(PipelineConfig, EurocYamlLoadsAndMatchesTheEurocSensorFiles) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  PipelineConfig cfg;
  std::string err;
  ASSERT_TRUE(loadPipelineConfigFile(kConfig, &cfg, &err)) << err;
  CameraCalibration euroc;
  ASSERT_TRUE(loadEurocCameraYaml(aslDir() + "/mav0/cam0/sensor.yaml", &euroc, &err)) << err;
  EXPECT_EQ((cfg.camera.intrinsics - euroc.intrinsics).norm(), 0.0);
  EXPECT_EQ((cfg.camera.distortion - euroc.distortion).norm(), 0.0);
  EXPECT_EQ(cfg.camera.width_px, 752);
  EXPECT_EQ(cfg.camera.height_px, 480);
  const double rot = angleBetween(cfg.camera.extrinsics.q_b_c, euroc.extrinsics.q_b_c);
  const double pos = (cfg.camera.extrinsics.p_c_in_b - euroc.extrinsics.p_c_in_b).norm();
  std::printf("config vs EuRoC sensor.yaml: extrinsic rotation %.3g rad, translation %.3g m\n", rot, pos);
  EXPECT_LT(rot, 1e-9);
  EXPECT_LT(pos, 1e-12);
  // The estimator gets the same calibration.
  EXPECT_LT(angleBetween(cfg.estimator.extrinsics.q_b_c, euroc.extrinsics.q_b_c), 1e-9);
  EXPECT_NEAR(cfg.estimator.focal_length_px, 0.5 * (458.654 + 457.296), 1e-9);
  EXPECT_DOUBLE_EQ(cfg.estimator.propagator.noise.gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(cfg.estimator.propagator.noise.accel_random_walk, 3.0e-3);
  EXPECT_EQ(cfg.frontend.detector.max_features, 150);
  std::ostringstream os;
  cfg.print(os);
  EXPECT_NE(os.str().find("458.654"), std::string::npos);
}

TEST(PipelineConfig, KalibrCamchainGivesTheSameCalibrationAsTBS) {
  const std::string text = readFile(kConfig);
  PipelineConfig tbs, kalibr;
  ASSERT_EQ(errorsOf(text, &tbs), "");
  ASSERT_EQ(errorsOf(replaced(text, "kalibr_camchain: \"\"", "kalibr_camchain: kalibr_camchain_example.yaml"), &kalibr), "");
  EXPECT_NE(kalibr.camera_source.find("Kalibr"), std::string::npos);
  const double rot = angleBetween(kalibr.camera.extrinsics.q_b_c, tbs.camera.extrinsics.q_b_c);
  const double pos = (kalibr.camera.extrinsics.p_c_in_b - tbs.camera.extrinsics.p_c_in_b).norm();
  std::printf("Kalibr T_cam_imu vs EuRoC T_BS: rotation %.3g rad, translation %.3g m\n", rot, pos);
  EXPECT_LT(rot, 1e-9);
  EXPECT_LT(pos, 1e-9);
  EXPECT_EQ((kalibr.camera.intrinsics - tbs.camera.intrinsics).norm(), 0.0);
  EXPECT_DOUBLE_EQ(kalibr.camera.rate_hz, 20.0);  // camchains have no rate: the config's is kept
}

TEST(PipelineConfig, TCamImuInTheConfigIsInvertedCorrectly) {
  // A camera 10 cm ahead of the IMU along body x, rotated 90 deg about z: T_cam_imu is body->camera.
  std::string text = readFile(kConfig);
  const auto b = text.find("  T_BS:");
  const auto e = text.find("0.0, 0.0, 0.0, 1.0]", b) + std::string("0.0, 0.0, 0.0, 1.0]").size();
  text.replace(b, e - b, "  T_cam_imu:\n  - [0, 1, 0, 0]\n  - [-1, 0, 0, 0.1]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, 1]");
  PipelineConfig cfg;
  ASSERT_EQ(errorsOf(text, &cfg), "");
  // p_c_in_b = -R_c_b^T t = (0.1, 0, 0); R_b_c = R_c_b^T maps camera x to body +y.
  EXPECT_NEAR((cfg.camera.extrinsics.p_c_in_b - Vec3(0.1, 0, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((cfg.camera.extrinsics.q_b_c.rotate(Vec3::UnitX()) - Vec3(0, 1, 0)).norm(), 0.0, 1e-12);
  // Both keys at once is ambiguous: refused by name.
  const std::string both = replaced(readFile(kConfig), "  kalibr_camchain:", "  T_cam_imu: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n  kalibr_camchain:");
  EXPECT_NE(errorsOf(both).find("'camera/T_cam_imu' given together with camera/T_BS"), std::string::npos) << errorsOf(both);
}

// One table of distortion-model names (camera/calibration.h): the config accepts every name the
// calibration-file readers accept, with the same meaning.
TEST(PipelineConfig, DistortionModelNamesAreTheCalibrationReadersOnes) {
  const std::string text = readFile(kConfig);
  ASSERT_NE(text.find("distortion_model: radtan"), std::string::npos);
  for (const auto& n : distortionModelNames()) {
    PipelineConfig cfg;
    const std::string err = errorsOf(replaced(text, "distortion_model: radtan", "distortion_model: " + n.first), &cfg);
    if (n.second == DistortionModel::kNone) continue;  // none with 4 coefficients: a separate check
    EXPECT_EQ(err, "") << n.first;
    EXPECT_EQ(cfg.camera.distortion_model, n.second) << n.first;
  }
}

TEST(PipelineConfig, EveryMissingRequiredKeyIsNamed) {
  const std::string text = readFile(kConfig);
  const std::vector<std::string> optional = {"camera/camera_model", "camera/timeshift_cam_imu_s",
                                             "camera/kalibr_camchain"};
  int checked = 0;
  for (const auto& leaf : leafKeys(text)) {
    const std::string& key = leaf.first;
    if (std::find(optional.begin(), optional.end(), key) != optional.end()) continue;
    // T_BS spans 4 lines.
    const std::size_t lines = key == "camera/T_BS" ? 4 : 1;
    const std::string errors = errorsOf(withoutLine(text, leaf.second, lines));
    const std::string want = key == "camera/T_BS" ? "'camera/T_BS' is missing" : "'" + key + "' is missing";
    EXPECT_NE(errors.find(want), std::string::npos) << "removing " << key << " gave: " << errors;
    ++checked;
  }
  std::printf("removed each of %d required keys in turn: each was reported by name\n", checked);
  EXPECT_GE(checked, 11);  // camera/ (6) and imu/ (5); frontend/, estimator/, ros/ keys are optional
}

TEST(PipelineConfig, InvalidValuesAreNamed) {
  const std::string text = readFile(kConfig);
  // Options (all optional, so given as overrides).
  const std::vector<std::pair<std::string, std::string>> options = {
      {"frontend/detector/max_features=150.5", "'frontend/detector/max_features' must be an integer"},
      {"frontend/detector/max_features=-3", "frontend/detector/max_features must be >= 1, got -3"},
      {"frontend/ransac/method=three_point", "'frontend/ransac/method' must be one of none, two_point, essential"},
      {"estimator/pruning=newest", "'estimator/pruning' must be one of"},
      {"estimator/max_clones=2", "estimator/max_clones must be >= 3, got 2"},
      {"estimator/dynamic_max_window_s=3.5", "estimator/dynamic_max_window_s (3.5 s) is longer than max_keyframes"},
      {"estimator/max_slam_features=-1", "estimator/max_slam_features must be in [0, 200], got -1"},
      {"frontend/orb_gate/enabled=yes please", "'frontend/orb_gate/enabled' must be true or false"},
      {"estimator/health_max_nis_per_dof=0.5", "estimator/health_max_nis_per_dof must be > 1 (its expectation is 1)"},
  };
  for (const auto& c : options) {
    const std::string errors = errorsOf(text, nullptr, {c.first});
    EXPECT_NE(errors.find(c.second), std::string::npos) << c.first << " gave: " << errors;
    std::printf("--set %-40s -> %s\n", c.first.c_str(), errors.substr(0, errors.find('\n')).c_str());
  }
  struct Case {
    std::string from, to, want;
  };
  const std::vector<Case> cases = {
      {"gyroscope_noise_density: 1.6968e-04", "gyroscope_noise_density: -1", "gyro"},
      {"resolution: [752, 480]", "resolution: [752]", "'camera/resolution' must have 2 numbers"},
      {"intrinsics: [458.654,", "intrinsics: [abc,", "'camera/intrinsics'"},
      {"distortion_model: radtan", "distortion_model: fisheye62", "'camera/distortion_model' must be one of"},
      {"-0.999880929698,", "-0.5,", "camera/T_BS"},
  };
  for (const auto& c : cases) {
    const std::string errors = errorsOf(replaced(text, c.from, c.to));
    EXPECT_NE(errors.find(c.want), std::string::npos) << c.to << " gave: " << errors;
    std::printf("%-40s -> %s\n", c.to.c_str(), errors.substr(0, errors.find('\n')).c_str());
  }
}

TEST(PipelineConfig, AslFolderCalibrationOverridesTheConfig) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  PipelineConfig cfg;
  std::string err, applied;
  ASSERT_TRUE(loadPipelineConfigFile(kConfig, &cfg, &err)) << err;
  // Make the config's camera deliberately different: the ASL folder's values must win.
  cfg.camera.intrinsics[0] = 400.0;
  cfg.estimator.propagator.noise.gyro_noise_density = 1.0;
  ASSERT_TRUE(applyAslCalibration(aslDir(), &cfg, &applied, &err)) << err;
  std::printf("%s", applied.c_str());
  EXPECT_NE(applied.find("cam0/sensor.yaml"), std::string::npos);
  EXPECT_NE(applied.find("imu0/sensor.yaml"), std::string::npos);
  EXPECT_DOUBLE_EQ(cfg.camera.intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(cfg.estimator.propagator.noise.gyro_noise_density, 1.6968e-04);
  EXPECT_NEAR(cfg.estimator.focal_length_px, 0.5 * (458.654 + 457.296), 1e-9);
  // A folder without sensor files changes nothing.
  PipelineConfig before = cfg;
  ASSERT_TRUE(applyAslCalibration("/nonexistent", &cfg, &applied, &err));
  EXPECT_TRUE(applied.empty());
  EXPECT_DOUBLE_EQ(cfg.camera.intrinsics[0], before.camera.intrinsics[0]);
}

// The option lists (config/option_list.h) are the one declaration of every option: the defaults
// pass their own checks, every option says what it means, and no key is declared twice.
TEST(OptionLists, DefaultsAreValidDocumentedAndUnique) {
  auto check = [](const std::string& name, const std::vector<std::string>& errors, const auto& entries) {
    EXPECT_TRUE(errors.empty()) << name << ": " << (errors.empty() ? "" : errors.front());
    std::set<std::string> keys;
    for (const auto& e : entries) {
      EXPECT_FALSE(e.comment.empty()) << name << "/" << e.key << " has no meaning documented";
      EXPECT_TRUE(keys.insert(e.key).second) << name << "/" << e.key << " declared twice";
    }
    std::printf("%s: %zu options, defaults valid\n", name.c_str(), keys.size());
    return keys.size();
  };
  const std::size_t n = check("frontend", frontendOptionList().errors(FrontendOptions()), frontendOptionList().entries()) +
                        check("estimator", estimatorOptionList().errors(EstimatorOptions()), estimatorOptionList().entries());
  EXPECT_GE(n, 140u);
  EXPECT_EQ(EstimatorOptions().validate(), "");
  EXPECT_EQ(FrontendOptions().validate(), "");
}

// Every key of the generated reference (scripts/offline --print-parameters yaml) is read into its
// field: the reference with every value changed where a change is unambiguous (booleans flipped,
// numbers nudged within their checks) loads, and the loaded options print those values.
TEST(OptionLists, EveryListedKeyReachesItsField) {
  std::ostringstream yaml;
  writeYaml(yaml, "frontend", frontendOptionList(), FrontendOptions());
  writeYaml(yaml, "estimator", estimatorOptionList(), EstimatorOptions());
  PipelineConfig loaded;
  ASSERT_EQ(errorsOf(readFile(kConfig) + yaml.str(), &loaded), "");
  // Flip every boolean through an override and see it arrive.
  int flipped = 0;
  for (const auto& e : estimatorOptionList().entries()) {
    if (e.type != "bool") continue;
    const bool was = e.format(EstimatorOptions()) == "true";
    PipelineConfig c;
    ASSERT_EQ(errorsOf(readFile(kConfig), &c, {"estimator/" + e.key + (was ? "=false" : "=true")}), "") << e.key;
    EXPECT_EQ(e.format(c.estimator), was ? "false" : "true") << e.key;
    ++flipped;
  }
  // And every number: set to its default x 1.01 (+1 for integers) where that passes its check.
  int moved = 0;
  for (const auto& e : estimatorOptionList().entries()) {
    if (e.type != "double" && e.type != "int") continue;
    const double d = std::stod(e.format(EstimatorOptions()));
    const std::string v = e.type == "int" ? std::to_string(static_cast<long>(d) + 1) : std::to_string(d * 1.01 + 1e-9);
    PipelineConfig c;
    const std::string err = errorsOf(readFile(kConfig), &c, {"estimator/" + e.key + "=" + v});
    if (!err.empty()) continue;  // the nudge broke a rule (e.g. a bound at the default)
    EXPECT_NEAR(std::stod(e.format(c.estimator)), std::stod(v), 1e-6 * std::fabs(std::stod(v)) + 1e-12) << e.key;
    ++moved;
  }
  std::printf("booleans flipped: %d, numbers moved: %d\n", flipped, moved);
  EXPECT_GE(flipped, 7);
  EXPECT_GE(moved, 90);
}

// A misspelt key is never a silently kept default: it is an error naming it and the key it resembles.
TEST(OptionLists, UnknownKeysAreErrorsWithASuggestion) {
  const std::string text = readFile(kConfig) + "estimator:\n  max_clone: 30\nfrontend:\n  klt:\n    windw_px: 15\n";
  const std::string errors = errorsOf(text);
  std::printf("%s\n", errors.c_str());
  EXPECT_NE(errors.find("'estimator/max_clone' is not a known parameter (did you mean 'estimator/max_clones'?)"),
            std::string::npos);
  EXPECT_NE(errors.find("'frontend/klt/windw_px' is not a known parameter (did you mean 'frontend/klt/window_px'?)"),
            std::string::npos);
  EXPECT_NE(errorsOf(readFile(kConfig), nullptr, {"estimator/no_such_thing=1"}).find("'estimator/no_such_thing'"),
            std::string::npos);
}

// validate() reports every bad value at once (one start-up shows them all), each with its value.
TEST(OptionLists, EveryBadValueIsReportedAtOnce) {
  PipelineConfig c;
  const std::string errors = errorsOf(readFile(kConfig), &c,
                                      {"estimator/max_clones=2", "estimator/min_depth_m=-1", "estimator/zupt_persist_frames=0",
                                       "frontend/klt/window_px=4"});
  std::printf("%s\n", errors.c_str());
  for (const char* want : {"estimator/max_clones must be >= 3, got 2", "estimator/min_depth_m must be > 0, got -1.0",
                           "estimator/zupt_persist_frames must be >= 1, got 0",
                           "frontend/klt/window_px must be odd and >= 5, got 4",
                           "estimator/max_track_length must be <= max_clones"})
    EXPECT_NE(errors.find(want), std::string::npos) << want;
  EstimatorOptions o;
  o.window.max_clones = 2;
  o.zupt.chi2_multiplier = 0.0;
  const std::string v = o.validate();
  EXPECT_EQ(std::count(v.begin(), v.end(), '\n'), 2) << v;  // 3 messages: the two values and max_track_length
}

TEST(OptionLists, OverridesChangeOneValueAndAreChecked) {
  PipelineConfig c;
  ASSERT_EQ(errorsOf(readFile(kConfig), &c, {"estimator/max_clones=25", "frontend/ransac/method=essential"}), "");
  EXPECT_EQ(c.estimator.window.max_clones, 25);
  EXPECT_EQ(c.frontend.ransac.method, RansacMethod::kEssential);
  EXPECT_EQ(c.estimator.max_track_length, EstimatorOptions().max_track_length);
  EXPECT_NE(errorsOf(readFile(kConfig), nullptr, {"estimator/max_clones"}).find("not of the form"), std::string::npos);
  EXPECT_NE(errorsOf(readFile(kConfig), nullptr, {"estimator/max_clones=abc"}).find("must be an integer"),
            std::string::npos);
}

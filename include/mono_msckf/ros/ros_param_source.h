// ParamSource over the ROS parameter server (a nodelet's private namespace), so the nodelets read
// and validate their configuration with exactly the code the offline runner uses on the YAML file.
#pragma once

#include <string>

#include <ros/node_handle.h>

#include "mono_msckf/core/config/param_source.h"

namespace mono_msckf {

class RosParamSource : public ParamSource {
 public:
  explicit RosParamSource(const ros::NodeHandle& nh) : nh_(nh) {}

  bool has(const std::string& key) const override;
  bool getDouble(const std::string& key, double* value, std::string* why) const override;
  bool getInt(const std::string& key, int* value, std::string* why) const override;
  bool getBool(const std::string& key, bool* value, std::string* why) const override;
  bool getString(const std::string& key, std::string* value, std::string* why) const override;
  bool getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const override;
  std::string describe() const override { return "ROS parameters under " + nh_.getNamespace(); }
  std::vector<std::string> keysUnder(const std::string& prefix) const override;

 private:
  ros::NodeHandle nh_;
};

}  // namespace mono_msckf

#include "mono_msckf/core/config/pipeline_config.h"
#include "mono_msckf/ros/adapter_options.h"

namespace mono_msckf {

// The nodelets' start-up: every pipeline and adapter parameter from the private namespace, validated
// together. False with every problem (one per line, each naming its parameter) in *errors.
bool loadRosConfig(const ros::NodeHandle& pnh, PipelineConfig* cfg, AdapterOptions* ros, std::string* errors);

}  // namespace mono_msckf

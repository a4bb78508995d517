#include "mono_msckf/ros/ros_param_source.h"

#include <cmath>

#include <XmlRpcValue.h>

namespace mono_msckf {
namespace {

bool fetch(const ros::NodeHandle& nh, const std::string& key, XmlRpc::XmlRpcValue* v, std::string* why) {
  if (!nh.getParam(key, *v)) {
    *why = "is missing";
    return false;
  }
  return true;
}

bool toDouble(XmlRpc::XmlRpcValue& v, double* out) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
    *out = static_cast<double>(v);
  } else if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
    *out = static_cast<int>(v);
  } else {
    return false;
  }
  return std::isfinite(*out);
}

bool flatten(XmlRpc::XmlRpcValue& v, std::vector<double>* out) {
  if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) return false;
  for (int i = 0; i < v.size(); ++i) {
    if (v[i].getType() == XmlRpc::XmlRpcValue::TypeArray) {
      if (!flatten(v[i], out)) return false;
      continue;
    }
    double d = 0.0;
    if (!toDouble(v[i], &d)) return false;
    out->push_back(d);
  }
  return true;
}

}  // namespace

std::vector<std::string> RosParamSource::keysUnder(const std::string& prefix) const {
  std::vector<std::string> names, out;
  if (!nh_.getParamNames(names)) return out;
  // The server lists resolved leaf names ("/msckf/estimator/max_clones").
  const std::string root = nh_.resolveName(prefix) + "/";
  const std::string ns = nh_.getNamespace() == "/" ? "/" : nh_.getNamespace() + "/";
  for (const auto& n : names)
    if (n.compare(0, root.size(), root) == 0) out.push_back(n.substr(ns.size()));
  return out;
}

bool RosParamSource::has(const std::string& key) const { return nh_.hasParam(key); }

bool RosParamSource::getDouble(const std::string& key, double* value, std::string* why) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, key, &v, why)) return false;
  if (!toDouble(v, value)) {
    *why = "must be a finite number";
    return false;
  }
  return true;
}

bool RosParamSource::getInt(const std::string& key, int* value, std::string* why) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, key, &v, why)) return false;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeInt) {
    *why = "must be an integer";
    return false;
  }
  *value = static_cast<int>(v);
  return true;
}

bool RosParamSource::getBool(const std::string& key, bool* value, std::string* why) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, key, &v, why)) return false;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) {
    *why = "must be true or false";
    return false;
  }
  *value = static_cast<bool>(v);
  return true;
}

bool RosParamSource::getString(const std::string& key, std::string* value, std::string* why) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, key, &v, why)) return false;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeString) {
    *why = "must be a string";
    return false;
  }
  *value = static_cast<std::string>(v);
  return true;
}

bool RosParamSource::getDoubleList(const std::string& key, std::vector<double>* value, std::string* why) const {
  XmlRpc::XmlRpcValue v;
  if (!fetch(nh_, key, &v, why)) return false;
  // OpenCV-style matrices ({rows, cols, data}) as in EuRoC's T_BS.
  if (v.getType() == XmlRpc::XmlRpcValue::TypeStruct && v.hasMember("data")) {
    XmlRpc::XmlRpcValue data = v["data"];
    v = data;
  }
  std::vector<double> tmp;
  if (!flatten(v, &tmp)) {
    *why = "must be a list of finite numbers";
    return false;
  }
  *value = std::move(tmp);
  return true;
}

}  // namespace mono_msckf

namespace mono_msckf {

bool loadRosConfig(const ros::NodeHandle& pnh, PipelineConfig* cfg, AdapterOptions* ros, std::string* errors) {
  RosParamSource src(pnh);
  ParamReader reader(src);
  PipelineConfig c;
  AdapterOptions a;
  // A relative camera/kalibr_camchain is resolved against the working directory (launch files
  // pass absolute paths, e.g. $(find mono_msckf)/config/...).
  readPipelineConfig(&reader, "", &c);
  readAdapterOptions(&reader, &a);
  if (!reader.ok()) {
    *errors = reader.errorText();
    return false;
  }
  const std::string v = c.finalizeAndValidate();
  if (!v.empty()) {
    *errors = v;
    return false;
  }
  *cfg = c;
  *ros = a;
  return true;
}

}  // namespace mono_msckf

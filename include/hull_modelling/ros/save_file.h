#pragma once

// The answer to a SaveFile service call, the same in every node.

#include <exception>
#include <functional>
#include <string>

#include <ros/console.h>

#include <hull_modelling/SaveFile.h>

namespace hull_modelling {
namespace nodes {

/// Runs `action` (which returns the message of its success) for the request's
/// path and fills the response: success and message, or the reason it failed.
/// Logs the outcome as "<node>: ..." ; `what` names the action ("saving the map").
/// Returns true: the service call itself succeeds either way.
inline bool answerSaveFile(const std::string& node, const std::string& what,
                           const std::string& path, SaveFile::Response& res,
                           const std::function<std::string()>& action) {
  if (path.empty()) {
    res.success = false;
    res.message = "no path given";
  } else {
    try {
      res.message = action();
      res.success = true;
    } catch (const std::exception& e) {
      res.success = false;
      res.message = e.what();
    }
  }
  if (res.success) {
    ROS_INFO("%s: %s", node.c_str(), res.message.c_str());
  } else {
    ROS_WARN("%s: %s %s failed: %s", node.c_str(), what.c_str(), path.c_str(), res.message.c_str());
  }
  return true;
}

}  // namespace nodes
}  // namespace hull_modelling

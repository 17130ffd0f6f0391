#pragma once

// A small JSON writer for summaries, parameters and reports.

#include <string>
#include <utility>
#include <vector>

namespace hull_modelling {
namespace common {

/// A JSON object whose members keep the order they were added in.
class JsonObject {
 public:
  JsonObject& add(const std::string& key, double value);
  /// A number with more significant digits than the default 10 (stamps in
  /// seconds since 1970 need 16 for microseconds).
  JsonObject& add(const std::string& key, double value, int significant_digits);
  JsonObject& add(const std::string& key, int value) {
    return add(key, static_cast<double>(value));
  }
  JsonObject& add(const std::string& key, unsigned value) {
    return add(key, static_cast<double>(value));
  }
  JsonObject& add(const std::string& key, bool value);
  JsonObject& add(const std::string& key, const std::string& value);
  JsonObject& add(const std::string& key, const char* value) {
    return add(key, std::string(value));
  }
  JsonObject& add(const std::string& key, const std::vector<double>& values);
  JsonObject& add(const std::string& key, const JsonObject& value);
  JsonObject& add(const std::string& key, const std::vector<JsonObject>& values);

  /// Pretty-printed with two-space indents. Non-finite numbers are written as null.
  std::string dump(int indent = 0) const;

  static std::string quote(const std::string& s);
  static std::string number(double v, int significant_digits = 10);

 private:
  std::vector<std::pair<std::string, std::string>> members_;  // key, encoded value
  std::vector<bool> nested_;
};

}  // namespace common
}  // namespace hull_modelling

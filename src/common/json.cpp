#include "hull_modelling/common/json.h"

#include <cmath>
#include <cstdio>

namespace hull_modelling {
namespace common {

std::string JsonObject::quote(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

std::string JsonObject::number(double v, int significant_digits) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.*g", significant_digits, v);
  return buf;
}

JsonObject& JsonObject::add(const std::string& key, double value) {
  members_.emplace_back(key, number(value));
  nested_.push_back(false);
  return *this;
}

JsonObject& JsonObject::add(const std::string& key, double value, int significant_digits) {
  members_.emplace_back(key, number(value, significant_digits));
  nested_.push_back(false);
  return *this;
}

JsonObject& JsonObject::add(const std::string& key, bool value) {
  members_.emplace_back(key, value ? "true" : "false");
  nested_.push_back(false);
  return *this;
}

JsonObject& JsonObject::add(const std::string& key, const std::string& value) {
  members_.emplace_back(key, quote(value));
  nested_.push_back(false);
  return *this;
}

JsonObject& JsonObject::add(const std::string& key, const std::vector<double>& values) {
  std::string s = "[";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + number(values[i]);
  members_.emplace_back(key, s + "]");
  nested_.push_back(false);
  return *this;
}

JsonObject& JsonObject::add(const std::string& key, const JsonObject& value) {
  // Nested objects are stored unrendered-indent-free and re-indented on dump.
  members_.emplace_back(key, value.dump(0));
  nested_.push_back(true);
  return *this;
}

JsonObject& JsonObject::add(const std::string& key, const std::vector<JsonObject>& values) {
  std::string s = "[";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + values[i].dump(0);
  members_.emplace_back(key, s + "]");
  nested_.push_back(true);
  return *this;
}

namespace {

// Re-indents a rendered value by `indent` levels after each newline.
std::string indented(const std::string& value, int indent) {
  std::string out;
  const std::string pad(2 * indent, ' ');
  for (const char c : value) {
    out += c;
    if (c == '\n') out += pad;
  }
  return out;
}

}  // namespace

std::string JsonObject::dump(int indent) const {
  if (members_.empty()) return "{}";
  const std::string pad(2 * (indent + 1), ' ');
  std::string out = "{\n";
  for (size_t i = 0; i < members_.size(); ++i) {
    out += pad + quote(members_[i].first) + ": " +
           (nested_[i] ? indented(members_[i].second, indent + 1) : members_[i].second);
    out += i + 1 < members_.size() ? ",\n" : "\n";
  }
  return out + std::string(2 * indent, ' ') + "}";
}

}  // namespace common
}  // namespace hull_modelling

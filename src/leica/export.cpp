#include "hull_modelling/leica/export.h"

#include <cctype>
#include <cmath>
#include <cstdio>

namespace hull_modelling {
namespace leica {

const SurveyedPoint* Export::findPoint(const std::string& name) const {
  for (const SurveyedPoint& p : points) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

std::pair<const InstrumentSetup*, const Scan*> Export::findScan(const std::string& name) const {
  for (const InstrumentSetup& setup : setups) {
    for (const Scan& scan : setup.scans) {
      if (scan.name == name) return {&setup, &scan};
    }
  }
  return {nullptr, nullptr};
}

size_t Export::scanCount() const {
  size_t n = 0;
  for (const InstrumentSetup& setup : setups) n += setup.scans.size();
  return n;
}

size_t Export::scanPointCount() const {
  size_t n = 0;
  for (const InstrumentSetup& setup : setups) {
    for (const Scan& scan : setup.scans) n += scan.points.size();
  }
  return n;
}

Eigen::Vector3d Export::defaultOrigin() const {
  if (!setups.empty()) return setups.front().origin();
  if (!points.empty()) return points.front().position;
  return Eigen::Vector3d::Zero();
}

namespace {

// Days from 1970-01-01 to a proleptic Gregorian date.
int64_t daysFromCivil(int64_t y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t year_of_era = y - era * 400;
  const int64_t day_of_year = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const int64_t day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
  return era * 146097 + day_of_era - 719468;
}

void civilFromDays(int64_t z, int64_t* y, int* m, int* d) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t day_of_era = z - era * 146097;
  const int64_t year_of_era =
      (day_of_era - day_of_era / 1460 + day_of_era / 36524 - day_of_era / 146096) / 365;
  const int64_t day_of_year =
      day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
  const int64_t mp = (5 * day_of_year + 2) / 153;
  *d = static_cast<int>(day_of_year - (153 * mp + 2) / 5 + 1);
  *m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  *y = year_of_era + era * 400 + (*m <= 2 ? 1 : 0);
}

// Reads exactly `digits` decimal digits at s[*pos].
bool readDigits(const std::string& s, size_t* pos, int digits, int* value) {
  if (*pos + digits > s.size()) return false;
  int v = 0;
  for (int k = 0; k < digits; ++k) {
    const char c = s[*pos + k];
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *pos += digits;
  *value = v;
  return true;
}

bool expect(const std::string& s, size_t* pos, char c) {
  if (*pos >= s.size() || s[*pos] != c) return false;
  ++*pos;
  return true;
}

}  // namespace

std::optional<double> parseIsoTime(const std::string& raw) {
  size_t begin = 0, end = raw.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(raw[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(raw[end - 1]))) --end;
  const std::string s = raw.substr(begin, end - begin);
  size_t pos = 0;
  int year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0;
  if (!readDigits(s, &pos, 4, &year) || !expect(s, &pos, '-') || !readDigits(s, &pos, 2, &month) ||
      !expect(s, &pos, '-') || !readDigits(s, &pos, 2, &day)) {
    return std::nullopt;
  }
  if (month < 1 || month > 12 || day < 1 || day > 31) return std::nullopt;
  double fraction = 0.0;
  int zone_seconds = 0;
  if (pos < s.size()) {
    if (s[pos] != 'T' && s[pos] != ' ') return std::nullopt;
    ++pos;
    if (!readDigits(s, &pos, 2, &hour) || !expect(s, &pos, ':') ||
        !readDigits(s, &pos, 2, &minute)) {
      return std::nullopt;
    }
    if (pos < s.size() && s[pos] == ':') {
      ++pos;
      if (!readDigits(s, &pos, 2, &second)) return std::nullopt;
      if (pos < s.size() && (s[pos] == '.' || s[pos] == ',')) {
        ++pos;
        double scale = 0.1;
        const size_t first = pos;
        while (pos < s.size() && s[pos] >= '0' && s[pos] <= '9') {
          fraction += (s[pos] - '0') * scale;
          scale *= 0.1;
          ++pos;
        }
        if (pos == first) return std::nullopt;
      }
    }
    if (hour > 23 || minute > 59 || second > 60) return std::nullopt;
    if (pos < s.size()) {
      if (s[pos] == 'Z') {
        ++pos;
      } else if (s[pos] == '+' || s[pos] == '-') {
        const int sign = s[pos] == '+' ? 1 : -1;
        ++pos;
        int zh = 0, zm = 0;
        if (!readDigits(s, &pos, 2, &zh)) return std::nullopt;
        if (pos < s.size()) {
          expect(s, &pos, ':');
          if (!readDigits(s, &pos, 2, &zm)) return std::nullopt;
        }
        if (zh > 23 || zm > 59) return std::nullopt;
        zone_seconds = sign * (zh * 3600 + zm * 60);
      }
    }
    if (pos != s.size()) return std::nullopt;
  }
  const int64_t days = daysFromCivil(year, month, day);
  const int64_t whole = days * 86400 + hour * 3600 + minute * 60 + second - zone_seconds;
  return static_cast<double>(whole) + fraction;
}

std::string formatIsoTime(double seconds) {
  const int64_t ms = std::llround(seconds * 1000.0);
  int64_t days = ms >= 0 ? ms / 86400000 : -((-ms + 86399999) / 86400000);
  const int64_t in_day = ms - days * 86400000;
  int64_t year;
  int month, day;
  civilFromDays(days, &year, &month, &day);
  char text[64];
  std::snprintf(text, sizeof(text), "%04lld-%02d-%02dT%02d:%02d:%02d.%03dZ",
                static_cast<long long>(year), month, day, static_cast<int>(in_day / 3600000),
                static_cast<int>(in_day / 60000 % 60), static_cast<int>(in_day / 1000 % 60),
                static_cast<int>(in_day % 1000));
  return text;
}

}  // namespace leica
}  // namespace hull_modelling

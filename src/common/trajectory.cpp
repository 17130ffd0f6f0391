#include "hull_modelling/common/trajectory.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace common {

Eigen::Isometry3d StampedPose::transform() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rotation.normalized().toRotationMatrix();
  t.translation() = translation;
  return t;
}

StampedPose StampedPose::fromTransform(double stamp, const Eigen::Isometry3d& t) {
  StampedPose p;
  p.stamp = stamp;
  p.translation = t.translation();
  p.rotation = Eigen::Quaterniond(t.rotation()).normalized();
  return p;
}

StampedPose interpolate(const StampedPose& a, const StampedPose& b, double s) {
  StampedPose p;
  p.stamp = a.stamp + s * (b.stamp - a.stamp);
  p.translation = a.translation + s * (b.translation - a.translation);
  p.rotation = a.rotation.normalized().slerp(s, b.rotation.normalized());
  return p;
}

Trajectory::Trajectory(std::vector<StampedPose> poses) : poses_(std::move(poses)) {
  for (size_t i = 1; i < poses_.size(); ++i) {
    if (!(poses_[i].stamp > poses_[i - 1].stamp)) {
      throw FormatError("trajectory stamps are not increasing at pose " + std::to_string(i));
    }
  }
}

void Trajectory::push_back(const StampedPose& pose) {
  if (!poses_.empty() && !(pose.stamp > poses_.back().stamp)) {
    throw FormatError("trajectory pose at " + std::to_string(pose.stamp) +
                      " s is not after the last one");
  }
  poses_.push_back(pose);
}

std::optional<StampedPose> Trajectory::at(double t, double slack) const {
  if (poses_.empty() || !std::isfinite(t)) return std::nullopt;
  if (t < startTime() - slack || t > endTime() + slack) return std::nullopt;
  if (t <= startTime()) {
    StampedPose p = poses_.front();
    p.stamp = t;
    return p;
  }
  if (t >= endTime()) {
    StampedPose p = poses_.back();
    p.stamp = t;
    return p;
  }
  const auto it = std::upper_bound(poses_.begin(), poses_.end(), t,
                                   [](double v, const StampedPose& p) { return v < p.stamp; });
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  StampedPose p = interpolate(a, b, (t - a.stamp) / (b.stamp - a.stamp));
  p.stamp = t;
  return p;
}

Trajectory readTum(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
  Trajectory trajectory;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ss(line);
    double v[8];
    int n = 0;
    std::string token;
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    while (ss >> token) {
      if (n == 8) throw FormatError(where + "more than 8 values (expected t x y z qx qy qz qw)");
      char* stop = nullptr;
      v[n] = std::strtod(token.c_str(), &stop);
      if (*stop != '\0' || !std::isfinite(v[n])) {
        throw FormatError(where + "'" + token + "' is not a finite number");
      }
      ++n;
    }
    if (n != 8) {
      throw FormatError(where + std::to_string(n) + " values, expected 8 (t x y z qx qy qz qw)");
    }
    StampedPose p;
    p.stamp = v[0];
    p.translation = Eigen::Vector3d(v[1], v[2], v[3]);
    p.rotation = Eigen::Quaterniond(v[7], v[4], v[5], v[6]);
    const double norm = p.rotation.norm();
    if (std::abs(norm - 1.0) > 1e-3) {
      throw FormatError(where + "quaternion norm is " + std::to_string(norm) + ", not 1");
    }
    p.rotation.normalize();
    if (!trajectory.empty() && !(p.stamp > trajectory.endTime())) {
      throw FormatError(where + "stamp " + token + " is not after the previous one");
    }
    trajectory.push_back(p);
  }
  if (in.bad()) throw IoError(path + ": read failed");
  return trajectory;
}

namespace {

// Fixed nine decimals (nanometres, nanoradians) without trailing zeros; -0 as 0.
std::string formatFixed(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9f", v + 0.0);
  std::string s(buf);
  s.erase(s.find_last_not_of('0') + 1);
  if (s.back() == '.') s.pop_back();
  return s == "-0" ? "0" : s;
}

}  // namespace

void writeTum(const std::string& path, const Trajectory& trajectory) {
  writeFileAtomically(
      path,
      [&](std::ostream& out) {
        out << "# timestamp tx ty tz qx qy qz qw\n";
        char stamp[64];
        for (const StampedPose& p : trajectory.poses()) {
          const Eigen::Quaterniond q = p.rotation.normalized();
          std::snprintf(stamp, sizeof(stamp), "%.9f", p.stamp);
          out << stamp;
          for (double v : {p.translation.x(), p.translation.y(), p.translation.z(), q.x(), q.y(),
                           q.z(), q.w()}) {
            out << ' ' << formatFixed(v);
          }
          out << '\n';
        }
      },
      /*binary=*/false);
}

}  // namespace common
}  // namespace hull_modelling

// evaluate_trajectory ESTIMATE.tum REFERENCE.tum [--no-align] [--json OUT] [--aligned OUT.tum]
//
// The absolute trajectory error of an estimate against a reference (both TUM),
// after the rigid alignment that minimises it, as evo_ape computes it: RMSE,
// mean and maximum of the translation error, and the RMSE as a percentage of the
// distance travelled by the reference.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/json.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/common/trajectory_eval.h"

using namespace hull_modelling;

namespace {

struct Options {
  std::string estimate;
  std::string reference;
  bool no_align = false;
  std::string json;
  std::string aligned;
};

std::vector<double> rowMajor(const Eigen::Isometry3d& t) {
  std::vector<double> v;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) v.push_back(t.matrix()(r, c));
  }
  return v;
}

int run(const Options& options) {
  const common::Trajectory estimate = common::readTum(options.estimate);
  const common::Trajectory reference = common::readTum(options.reference);
  if (estimate.empty()) throw common::FormatError(options.estimate + ": no poses");
  if (reference.empty()) throw common::FormatError(options.reference + ": no poses");
  const common::TrajectoryError e =
      common::absoluteTrajectoryError(estimate, reference, !options.no_align);
  if (e.matched < 2) {
    throw common::FormatError("only " + std::to_string(e.matched) + " pose(s) of " +
                              options.estimate + " fall within the time span of " +
                              options.reference + " (check that both use the same clock)");
  }
  const double percent = e.path_length > 0 ? 100.0 * e.rmse / e.path_length : 0.0;
  const Eigen::Vector3d t = e.alignment.translation();
  const Eigen::Matrix3d r = e.alignment.rotation();
  const double deg = 180.0 / M_PI;
  const Eigen::Vector3d ypr(std::atan2(r(1, 0), r(0, 0)) * deg,
                            std::asin(std::clamp(-r(2, 0), -1.0, 1.0)) * deg,
                            std::atan2(r(2, 1), r(2, 2)) * deg);
  std::printf("poses matched       %zu of %zu\n", e.matched, estimate.size());
  std::printf("path length         %.3f m\n", e.path_length);
  std::printf("ATE RMSE            %.4f m (%.3f %% of the distance)\n", e.rmse, percent);
  std::printf("ATE mean / max      %.4f / %.4f m\n", e.mean, e.max);
  if (!options.no_align) {
    std::printf(
        "alignment (reference_T_estimate) t = %.4f %.4f %.4f m, yaw/pitch/roll = %.3f "
        "%.3f %.3f deg\n",
        t.x(), t.y(), t.z(), ypr.x(), ypr.y(), ypr.z());
  }
  if (!options.json.empty()) {
    common::JsonObject j;
    j.add("estimate", options.estimate)
        .add("reference", options.reference)
        .add("aligned", !options.no_align)
        .add("matched", static_cast<double>(e.matched))
        .add("path_length_m", e.path_length)
        .add("ate_rmse_m", e.rmse)
        .add("ate_percent_of_distance", percent)
        .add("ate_mean_m", e.mean)
        .add("ate_max_m", e.max)
        .add("reference_T_estimate", rowMajor(e.alignment))
        .add("estimate_T_reference", rowMajor(e.alignment.inverse()));
    common::writeFileAtomically(
        options.json, [&](std::ostream& out) { out << j.dump() << "\n"; }, false);
  }
  if (!options.aligned.empty()) {
    common::Trajectory aligned;
    for (const common::StampedPose& p : estimate.poses()) {
      aligned.push_back(common::StampedPose::fromTransform(p.stamp, e.alignment * p.transform()));
    }
    common::writeTum(options.aligned, aligned);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  CLI::App app{"Absolute trajectory error of an estimate against a reference (TUM files)."};
  app.add_option("estimate", options.estimate, "estimated trajectory (TUM)")->required();
  app.add_option("reference", options.reference, "reference trajectory (TUM)")->required();
  app.add_flag("--no-align", options.no_align, "compare as given, without the rigid alignment");
  app.add_option("--json", options.json, "write the figures as JSON to this file");
  app.add_option("--aligned", options.aligned,
                 "write the estimate, moved by the alignment into the reference's frame (TUM)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "evaluate_trajectory: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evaluate_trajectory: %s\n", e.what());
    return 1;
  }
}

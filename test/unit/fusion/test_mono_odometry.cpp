#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/fusion/sonar_camera_scale.h"
#include "hull_modelling/sim/auv_recording.h"
#include "hull_modelling/sim/sonar_ping.h"

namespace hm = hull_modelling;
using hm::fusion::MonoFrame;
using hm::fusion::MonoOdometry;
using hm::fusion::TrackingState;

namespace {

// 16 s of the AUV's camera along the fouled hull, 1.5 m deep (5 images a
// second; sonar pings, which these tests do not need, rarely).
const hm::sim::AuvRecording& recording() {
  static const hm::sim::AuvRecording rec([] {
    hm::sim::SurveyConfig c;
    c.world = "hull";
    c.duration = 16.0;
    c.seed = 3;
    c.sonar.rate = 0.5;
    return c;
  }());
  return rec;
}

// The odometry's frames over the recording.
const std::vector<std::pair<double, MonoFrame>>& odometry() {
  static const std::vector<std::pair<double, MonoFrame>> frames = [] {
    const hm::sim::AuvRecording& rec = recording();
    MonoOdometry vo(rec.cameraModel());
    std::vector<std::pair<double, MonoFrame>> out;
    for (const auto& [stamp, image] : rec.images) {
      out.emplace_back(stamp, vo.track(hm::sim::AuvRecording::gray(image), stamp));
    }
    return out;
  }();
  return frames;
}

}  // namespace

// It initialises once, tracks every later image, and its trajectory, up to
// scale, follows the true camera: after a similarity alignment within 1 % of
// the distance travelled. Each tracked feature's point projects onto its pixel.
TEST(MonoOdometry, FollowsTheTrueCameraUpToScale) {
  const hm::sim::AuvRecording& rec = recording();
  const hm::frames::CameraModel camera = rec.cameraModel();
  MonoOdometry vo(camera);
  hm::common::Trajectory estimate, truth;
  size_t maps = 0, tracked = 0, after_first = 0, features = 0;
  for (const auto& [stamp, image] : rec.images) {
    const MonoFrame f = vo.track(hm::sim::AuvRecording::gray(image), stamp);
    maps += f.new_map;
    if (maps > 0) ++after_first;
    if (!f.has_pose) continue;
    ASSERT_EQ(f.map_id, 1u);
    ++tracked;
    estimate.push_back(hm::common::StampedPose::fromTransform(stamp, f.world_T_camera));
    truth.push_back(hm::common::StampedPose::fromTransform(stamp, *rec.hullTCamera(stamp)));
    EXPECT_GE(f.features.size(), 25u) << stamp;
    for (const hm::fusion::TrackedFeature& t : f.features) {
      ASSERT_GT(t.point.z(), 0.0);
      // Within the inlier threshold (2.5 times it after a keyframe's adjustment).
      EXPECT_LE((camera.project(t.point) - t.pixel).norm(), 2.5 * vo.config().reprojection_px)
          << stamp;
      ++features;
    }
  }
  EXPECT_EQ(maps, 1u);
  EXPECT_EQ(tracked, after_first);
  EXPECT_GT(tracked, rec.images.size() * 9 / 10);
  const hm::common::TrajectoryError e =
      hm::common::absoluteTrajectoryError(estimate, truth, true, true);
  EXPECT_GT(e.path_length, 3.0);
  EXPECT_LT(e.rmse, 0.01 * e.path_length) << e.rmse << " m over " << e.path_length << " m";
  EXPECT_GT(features, 100 * tracked);
}

// Blank images (the lamp off, the camera in open water) cannot be tracked: a
// few in a row lose the map, and the images after them start a new one.
TEST(MonoOdometry, LosesTheMapOnBlankImagesAndStartsANewOne) {
  const hm::sim::AuvRecording& rec = recording();
  MonoOdometry vo(rec.cameraModel());
  hm::frames::GrayImage blank = hm::sim::AuvRecording::gray(rec.images.front().second);
  std::fill(blank.data.begin(), blank.data.end(), 40);
  EXPECT_EQ(vo.track(blank, 0.0).state, TrackingState::kInitializing);
  std::vector<MonoFrame> frames;
  size_t k = 0;
  for (; k < rec.images.size() && frames.size() < 30; ++k) {
    frames.push_back(
        vo.track(hm::sim::AuvRecording::gray(rec.images[k].second), rec.images[k].first));
  }
  ASSERT_TRUE(frames.back().has_pose);
  ASSERT_EQ(frames.back().map_id, 1u);
  const double t = rec.images[k - 1].first;
  MonoFrame lost;
  for (int i = 1; i <= vo.config().lost_frames; ++i) {
    lost = vo.track(blank, t + 0.01 * i);
    EXPECT_EQ(lost.state, TrackingState::kLost);
    EXPECT_FALSE(lost.has_pose);
    EXPECT_TRUE(lost.features.empty());
  }
  bool again = false;
  for (; k < rec.images.size() && !again; ++k) {
    const MonoFrame f =
        vo.track(hm::sim::AuvRecording::gray(rec.images[k].second), rec.images[k].first);
    if (f.new_map) {
      again = true;
      EXPECT_EQ(f.map_id, 2u);
      EXPECT_TRUE(f.has_pose);
    }
  }
  EXPECT_TRUE(again);
}

// A gap in the images (0.8 s between two, dropped frames) leaves the motion model's
// prediction too far off for the search around it: the pose is found again in
// the same map from the descriptors alone (PnP with RANSAC), not by a new map.
TEST(MonoOdometry, FindsItsMapAgainAfterAGapInTheImages) {
  const hm::sim::AuvRecording& rec = recording();
  MonoOdometry vo(rec.cameraModel());
  size_t k = 0;
  MonoFrame f;
  for (; k < 30; ++k) {
    f = vo.track(hm::sim::AuvRecording::gray(rec.images[k].second), rec.images[k].first);
  }
  ASSERT_TRUE(f.has_pose);
  ASSERT_EQ(f.map_id, 1u);
  const Eigen::Vector3d before = rec.hullTCamera(rec.images[k - 1].first)->translation();
  k += 3;  // 0.6 s of images lost
  ASSERT_GT((rec.hullTCamera(rec.images[k].first)->translation() - before).norm(), 0.1);
  size_t tracked = 0;
  for (const size_t end = k + 10; k < end; ++k) {
    f = vo.track(hm::sim::AuvRecording::gray(rec.images[k].second), rec.images[k].first);
    EXPECT_EQ(f.map_id, 1u) << rec.images[k].first;
    tracked += f.has_pose;
  }
  EXPECT_EQ(tracked, 10u);
}

TEST(MonoOdometry, RefusesImagesOfAnotherSizeAndBadConfigs) {
  const hm::sim::AuvRecording& rec = recording();
  MonoOdometry vo(rec.cameraModel());
  hm::frames::GrayImage small;
  small.width = 320;
  small.height = 240;
  small.data.assign(320 * 240, 0);
  EXPECT_THROW(vo.track(small, 0.0), std::invalid_argument);
  hm::fusion::MonoOdometryConfig bad;
  bad.window = 1;
  EXPECT_THROW(MonoOdometry(rec.cameraModel(), bad), std::invalid_argument);
  EXPECT_THROW(MonoOdometry(hm::frames::CameraModel()), std::invalid_argument);
}

// The sonar's returns matched to the odometry's features give its scale: with
// a fifth of the returns made outliers, the estimate at the end lies within 2 %
// of the scale of the similarity aligning the odometry's last 5 s to the truth.
// A ping with no frame near it, or a new map, leaves no estimate to use.
TEST(SonarCameraScale, GivesTheOdometrysScaleDespiteOutliers) {
  const hm::sim::AuvRecording& rec = recording();
  const auto& frames = odometry();
  const hm::sim::SurveyConfig& c = rec.config();
  hm::fusion::SonarCameraScaleConfig config;
  config.vertical_aperture = c.sonar.vertical_aperture;
  hm::fusion::SonarCameraScale fusion(rec.cameraModel(), c.auvTCamera().inverse() * c.auvTSonar(),
                                      config);
  // Before any frame: nothing to match.
  const hm::fusion::ScaleUpdate none =
      fusion.addPing(hm::sim::toSonarPing(rec.pings.front().second, rec.pings.front().first));
  EXPECT_FALSE(none.used);
  EXPECT_FALSE(none.estimate.valid);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0), anywhere(0.3, 5.0);
  size_t next = 0, matched = 0;
  for (const auto& [stamp, sim_ping] : rec.pings) {
    for (; next < frames.size() && frames[next].first <= stamp; ++next) {
      fusion.addFrame(frames[next].first, frames[next].second);
    }
    const hm::fusion::ScaleUpdate up =
        fusion.addPing(hm::sim::toSonarPing(sim_ping, stamp), [&](auto* returns) {
          for (auto& r : *returns) {
            if (u(rng) < 0.2) r.range = anywhere(rng);
          }
        });
    matched += up.matches;
  }
  EXPECT_GT(matched, 25 * rec.pings.size());  // of some 40 per ping
  const hm::fusion::ScaleEstimate e = fusion.estimate();
  ASSERT_TRUE(e.valid);
  EXPECT_GT(e.rejected, e.used / 10);
  hm::common::Trajectory last, truth;
  const double end = frames.back().first;
  for (const auto& [stamp, f] : frames) {
    if (!f.has_pose || stamp < end - 5.0) continue;
    last.push_back(hm::common::StampedPose::fromTransform(stamp, f.world_T_camera));
    truth.push_back(hm::common::StampedPose::fromTransform(stamp, *rec.hullTCamera(stamp)));
  }
  const double true_scale = hm::common::absoluteTrajectoryError(last, truth, true, true).scale;
  EXPECT_NEAR(e.scale / true_scale, 1.0, 0.02) << e.scale << " against " << true_scale;
  const auto metric = fusion.metricPose();
  ASSERT_TRUE(metric);
  EXPECT_NEAR(metric->translation().norm(),
              e.scale * frames.back().second.world_T_camera.translation().norm(), 1e-9);
  // A new map of the odometry: its frames restart the window.
  MonoFrame other = frames.back().second;
  other.map_id = 2;
  fusion.addFrame(end + 0.2, other);
  const hm::fusion::ScaleUpdate after =
      fusion.addPing(hm::sim::toSonarPing(rec.pings.back().second, end + 0.2));
  EXPECT_EQ(after.estimate.resets, e.resets + 1);
}

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "frames_test_support.h"
#include "hull_modelling/frames/alignment.h"
#include "hull_modelling/frames/marker_frame.h"
#include "hull_modelling/sim/camera.h"
#include "hull_modelling/sim/motion.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/survey.h"

using namespace hull_modelling;
using namespace hull_modelling::frames;

namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Isometry3d pose(double x, double y, double z, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

// A valid sighting of hull_T_odom from a camera 3 m in front of the marker.
Sighting sightingOf(const Eigen::Isometry3d& hull_T_odom, double stamp, double yaw = 0.0) {
  Sighting s;
  s.stamp = stamp;
  const Eigen::Isometry3d hull_T_camera =
      test::lookAt(Eigen::Vector3d(0.3, -3.0, 0.2) + Eigen::Vector3d(std::sin(yaw), 0, 0),
                   Eigen::Vector3d::Zero());
  s.odom_T_camera = hull_T_odom.inverse() * hull_T_camera;
  s.pose.valid = true;
  s.pose.camera_T_hull = hull_T_camera.inverse();
  s.pose.distance = 3.0;
  s.pose.markers = 1;
  s.pose.information = Matrix6d::Identity() * 1e2;
  return s;
}

}  // namespace

TEST(Alignment, OneSightingGivesItsAlignmentAndGoalsTranslateExactly) {
  const Eigen::Isometry3d truth = pose(12.0, -3.0, 0.4, 0.3);
  AlignmentFilter filter;
  EXPECT_FALSE(filter.valid());
  EXPECT_EQ(filter.add(sightingOf(truth, 10.0)), AlignmentFilter::Verdict::kRestarted);
  ASSERT_TRUE(filter.valid());
  EXPECT_LT((filter.hullTOdom().matrix() - truth.matrix()).norm(), 1e-9);
  const Eigen::Isometry3d goal = pose(5.0, -8.0, 3.0, 1.2);
  const Eigen::Isometry3d in_odom = hullToOdom(filter.hullTOdom(), goal);
  EXPECT_LT((in_odom.matrix() - (filter.hullTOdom().inverse() * goal).matrix()).norm(), 1e-15);
  EXPECT_LT(((truth * in_odom).matrix() - goal.matrix()).norm(), 1e-9);
}

TEST(Alignment, RejectsInconsistentSightingsAndRestartsWhenTheyAgree) {
  const Eigen::Isometry3d truth = pose(2.0, 1.0, 0.0, 0.1);
  AlignmentConfig config;
  config.restart_after = 3;
  AlignmentFilter filter(config);
  filter.add(sightingOf(truth, 1.0));
  filter.add(sightingOf(truth, 2.0, 0.2));
  // A sighting 0.5 m off is an outlier: rejected, the estimate stays.
  const Eigen::Isometry3d jumped = Eigen::Translation3d(0.5, 0.0, 0.0) * truth;
  EXPECT_EQ(filter.add(sightingOf(jumped, 3.0)), AlignmentFilter::Verdict::kInconsistent);
  EXPECT_LT((filter.hullTOdom().translation() - truth.translation()).norm(), 1e-6);
  // A good one in between resets the count.
  EXPECT_EQ(filter.add(sightingOf(truth, 4.0)), AlignmentFilter::Verdict::kAccepted);
  EXPECT_EQ(filter.add(sightingOf(jumped, 5.0)), AlignmentFilter::Verdict::kInconsistent);
  EXPECT_EQ(filter.add(sightingOf(jumped, 6.0)), AlignmentFilter::Verdict::kInconsistent);
  // The third in a row that agrees: the odometry jumped, the estimate restarts.
  EXPECT_EQ(filter.add(sightingOf(jumped, 7.0)), AlignmentFilter::Verdict::kRestarted);
  EXPECT_LT((filter.hullTOdom().translation() - jumped.translation()).norm(), 1e-6);
  EXPECT_EQ(filter.sightings(), 3u);

  // Invalid, far and oblique sightings are refused.
  Sighting s = sightingOf(jumped, 8.0);
  s.pose.valid = false;
  EXPECT_EQ(filter.add(s), AlignmentFilter::Verdict::kInvalid);
  s = sightingOf(jumped, 8.0);
  s.pose.distance = config.max_distance + 1.0;
  EXPECT_EQ(filter.add(s), AlignmentFilter::Verdict::kTooFar);
  s = sightingOf(jumped, 8.0);
  s.pose.incidence = 80.0 * kDeg;
  EXPECT_EQ(filter.add(s), AlignmentFilter::Verdict::kTooOblique);

  // Time going back (a bag loops) starts afresh.
  EXPECT_EQ(filter.add(sightingOf(truth, 1.0)), AlignmentFilter::Verdict::kRestarted);
  EXPECT_EQ(filter.sightings(), 1u);
  filter.reset();
  EXPECT_FALSE(filter.valid());
}

// Two sightings of one alignment with different information: the estimate
// leans towards the better one in proportion, and old sightings fade.
TEST(Alignment, WeighsSightingsByInformationAndAge) {
  const Eigen::Isometry3d a = pose(1.0, 0.0, 0.0, 0.0);
  const Eigen::Isometry3d b = Eigen::Translation3d(0.0, 0.0, 0.1) * a;
  AlignmentConfig config;
  config.gate_distance = 0.5;
  config.drift_translation = config.drift_rotation = 0.0;
  AlignmentFilter filter(config);
  Sighting sa = sightingOf(a, 1.0), sb = sightingOf(b, 1.0);
  sb.pose.information *= 3.0;
  filter.add(sa);
  filter.add(sb);
  // The camera z is along hull y; a pure hull z offset keeps the same weight ratio.
  EXPECT_NEAR(filter.hullTOdom().translation().z(), 0.075, 2e-3);

  config.drift_translation = 0.1;
  config.drift_rotation = 0.01;
  AlignmentFilter fading(config);
  fading.add(sightingOf(a, 1.0));
  fading.add(sightingOf(b, 11.0));
  // Variances along z: b 0.01, a 0.01 + 0.1^2 * 10 s: z = 0.1 * 100 / (100 + 1 / 0.11).
  EXPECT_NEAR(fading.hullTOdom().translation().z(), 0.1 * 100.0 / (100.0 + 1.0 / 0.11), 2e-3);
}

// A simulated MAV flight in a calm harbour past the marker with a drifting
// odometry: with hull_T_odom from the sightings of its camera, the robot's
// position in `hull` is within 5 cm of the truth wherever a sighting was made in
// the last 5 s, for three drifts. The flight: in from 12 m, an oblique look from
// 3.5 m, along the side at 4 m, back past the marker, and away.
TEST(Alignment, SimulatedFlightWithDriftingOdometry) {
  sim::SurveyConfig survey;
  survey.motion.stopWaves();
  const sim::World world = sim::makeWorld(survey);
  const double t0 = survey.start_time, step = 0.1;
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  const Eigen::Vector3d centre = earth_T_tag.translation();
  const Eigen::Vector3d out = -earth_T_tag.linear().col(2);   // from the side, outwards
  const Eigen::Vector3d along = earth_T_tag.linear().col(0);  // along the ship
  const double facing = std::atan2(-out.y(), -out.x());
  auto at = [&](double a, double o, double hold = 0.0) {
    return sim::Waypoint{centre + a * along + o * out, facing, hold};
  };
  sim::WaypointTrajectory::Limits limits;
  limits.max_speed = 1.5;
  limits.tilt_with_acceleration = true;
  const sim::WaypointTrajectory mission(
      {at(10.0, 12.0, 1.0), at(2.5, 2.6, 2.0), at(-6.0, 4.0), at(-12.0, 4.0, 1.0),
       at(-2.5, 2.8, 2.0), at(8.0, 8.0), at(20.0, 8.0)},
      limits, t0);
  const int steps = static_cast<int>((mission.endTime() - t0) / step);
  auto hullTBase = [&](int k) {
    const double t = t0 + k * step;
    return sim::earthTHull(world, survey.motion, t).inverse() * mission.state(t).pose;
  };
  // The camera's images (2 Hz), rendered once.
  sim::RayCaster caster(world);
  sim::CameraConfig camera_config = survey.mav_camera;
  camera_config.encoding = "mono8";
  const sim::CameraRenderer renderer(caster, camera_config);
  const CameraModel camera =
      test::pinhole(camera_config.width, camera_config.height, camera_config.fx);
  const int image_every = 5;  // 2 images per second
  std::vector<GrayImage> images;
  for (int k = 0; k <= steps; k += image_every) {
    const double t = t0 + k * step;
    caster.setState(sim::earthTHull(world, survey.motion, t),
                    sim::waterLevel(world, survey.motion, t));
    const sim::CameraImage image = renderer.render(mission.state(t).pose * survey.mav_T_camera, k);
    images.push_back(
        GrayImage{static_cast<int>(image.width), static_cast<int>(image.height), image.data});
  }

  for (uint32_t seed : {17u, 18u, 19u}) {
    // The odometry integrates the true motion in 0.1 s steps, each with a
    // random error of 5 mm and 0.5 mrad per square root of a second (our LiDAR
    // odometry drifts by 3 cm in a minute on this survey), so that its error
    // grows along the path.
    std::vector<Eigen::Isometry3d> odometry;
    std::mt19937 rng(seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    const double sq = std::sqrt(step);
    Eigen::Isometry3d reported = Eigen::Isometry3d::Identity();
    for (int k = 0; k <= steps; ++k) {
      odometry.push_back(reported);
      const Eigen::Isometry3d motion =
          mission.state(t0 + k * step).pose.inverse() * mission.state(t0 + (k + 1) * step).pose;
      Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
      error.translation() =
          sq * Eigen::Vector3d(0.005 * gauss(rng), 0.005 * gauss(rng), 0.002 * gauss(rng));
      error.linear() =
          Eigen::AngleAxisd(sq * 0.0005 * gauss(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      reported = reported * motion * error;
    }

    MarkerFrameConfig config;
    config.bundle.markers = {
        MarkerSpec{"tag36h11", world.marker.id, world.marker.size, referenceTagPose()}};
    MarkerFramePipeline pipeline(config);
    int last_sighting = -1000, first_sighting = -1;
    size_t checked = 0;
    double worst = 0.0;
    for (int k = 0; k <= steps; ++k) {
      if (k % image_every == 0) {
        const Eigen::Isometry3d odom_T_camera = odometry[k] * survey.mav_T_camera;
        const ImageResult r =
            pipeline.processImage(t0 + k * step, images[k / image_every], camera, &odom_T_camera);
        if (r.sighting && (r.verdict == AlignmentFilter::Verdict::kAccepted ||
                           r.verdict == AlignmentFilter::Verdict::kRestarted)) {
          if (first_sighting < 0) first_sighting = k;
          last_sighting = k;
        }
      }
      if (pipeline.alignment().valid() && (k - last_sighting) * step <= 5.0 + 1e-9) {
        const Eigen::Vector3d estimate =
            (pipeline.alignment().hullTOdom() * odometry[k]).translation();
        const double error = (estimate - hullTBase(k).translation()).norm();
        worst = std::max(worst, error);
        EXPECT_LT(error, 0.05) << "seed " << seed << " at " << k * step << " s";
        ++checked;
      }
    }
    std::printf(
        "seed %u: first sighting %.0f s in; %zu sightings accepted, %zu poses rejected; worst "
        "error %.3f m over %zu checks\n",
        seed, first_sighting * step, pipeline.counters().accepted,
        pipeline.counters().rejected_poses, worst, checked);
    EXPECT_GE(pipeline.counters().accepted, 5u);
    EXPECT_GT(checked, 100u);
  }
}

// The default simulated MAV missions look at the marker first: with the true
// odometry, the camera's images (at the survey's rate) give an accepted sighting
// within the first 50 s, and the robot's position in `hull` from the alignment
// is within 10 cm of the truth at the first sighting (the marker still 6 m
// away: 30 pixels) and within 5 cm at every later one, waves and all.
TEST(Alignment, DefaultMavMissionsSightTheMarkerFirst) {
  for (const char* name : {"hull", "tank"}) {
    sim::SurveyConfig survey;
    survey.world = name;
    const sim::SurveySimulator simulator(survey);
    const sim::World& world = simulator.world();
    const sim::WaypointTrajectory& mission = simulator.trajectory();
    sim::RayCaster caster(world);
    sim::CameraConfig camera_config = survey.mav_camera;
    camera_config.encoding = "mono8";
    const sim::CameraRenderer renderer(caster, camera_config);
    const CameraModel camera =
        test::pinhole(camera_config.width, camera_config.height, camera_config.fx);
    MarkerFrameConfig config;
    config.bundle.markers = {
        MarkerSpec{"tag36h11", world.marker.id, world.marker.size, referenceTagPose()}};
    MarkerFramePipeline pipeline(config);
    const double t0 = survey.start_time;
    double first = -1.0, worst = 0.0;
    for (double t = t0; t <= t0 + 50.0; t += 1.0 / survey.mav_camera_rate) {
      const Eigen::Isometry3d earth_T_hull = sim::earthTHull(world, survey.motion, t);
      caster.setState(earth_T_hull, sim::waterLevel(world, survey.motion, t));
      const Eigen::Isometry3d earth_T_base = mission.state(t).pose;
      const sim::CameraImage image = renderer.render(earth_T_base * survey.mav_T_camera, 0);
      const Eigen::Isometry3d odom_T_camera =
          simulator.earthTOdom().inverse() * earth_T_base * survey.mav_T_camera;
      const ImageResult r = pipeline.processImage(
          t, GrayImage{static_cast<int>(image.width), static_cast<int>(image.height), image.data},
          camera, &odom_T_camera);
      if (!(r.sighting && (r.verdict == AlignmentFilter::Verdict::kAccepted ||
                           r.verdict == AlignmentFilter::Verdict::kRestarted))) {
        continue;
      }
      const bool first_sighting = first < 0;
      if (first_sighting) first = t - t0;
      const Eigen::Vector3d estimate =
          (pipeline.alignment().hullTOdom() * simulator.earthTOdom().inverse() * earth_T_base)
              .translation();
      const double error =
          (estimate - (earth_T_hull.inverse() * earth_T_base).translation()).norm();
      if (!first_sighting) worst = std::max(worst, error);
      EXPECT_LT(error, first_sighting ? 0.10 : 0.05) << name << " at " << t - t0 << " s";
    }
    std::printf(
        "%s: first sighting %.0f s in, %zu accepted, %zu poses rejected, worst %.3f m "
        "after the first\n",
        name, first, pipeline.counters().accepted, pipeline.counters().rejected_poses, worst);
    EXPECT_GE(first, 0.0) << name << ": no sighting in the first 50 s";
    EXPECT_GE(pipeline.counters().accepted, 2u) << name;
  }
}

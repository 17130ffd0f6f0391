// Image footprints: the selection rules, exact placement on a plane, the
// simulated MAV's images on the simulated hull (with a mesh and from a LiDAR
// sweep) against the true centre-ray hits, bad input, and the writers.

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/mesh/ray_query.h"
#include "hull_modelling/sim/basic_worlds.h"
#include "hull_modelling/sim/camera.h"
#include "hull_modelling/sim/lidar.h"
#include "hull_modelling/sim/motion.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/survey.h"
#include "test_support.h"

using namespace hull_modelling;
using Decision = frames::ImageSelector::ImageDecision;
using Report = frames::ImageSelector::ReportDecision;

namespace {

frames::CameraModel camera640() {
  frames::CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

// The plane z = 0 (100 m x 100 m, normal +z).
common::TriangleMesh groundPlane(float half = 50.0f) {
  sim::WorldPart part;
  sim::addQuad(part, {-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0},
               sim::Material::kGround);
  return part.mesh;
}

// From (0, 0, 10), pitched `tilt` rad from straight down towards +y.
Eigen::Isometry3d tiltedDown(double tilt, double height = 10.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  t.linear() = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix() * t.linear();
  t.translation() = Eigen::Vector3d(0, 0, height);
  return t;
}

frames::FootprintImage image(double stamp, const Eigen::Isometry3d& pose) {
  frames::FootprintImage i;
  i.stamp = stamp;
  i.hull_T_camera = pose;
  i.camera = camera640();
  i.image_file = "images/" + std::to_string(static_cast<int>(std::lround(stamp * 10))) + ".png";
  return i;
}

}  // namespace

TEST(ImageSelector, KeepsOneInEveryNAndEveryImageAReportNames) {
  frames::FootprintConfig config;  // one in 10, reports within 2 s
  frames::ImageSelector s(config);
  std::vector<int> kept;
  for (int i = 0; i < 25; ++i) {
    const Decision d = s.addImage(100.0 + 0.1 * i);
    if (d != Decision::kHeld) kept.push_back(i);
    EXPECT_EQ(d == Decision::kSelected, i % 10 == 0) << i;
  }
  EXPECT_EQ(kept, (std::vector<int>{0, 10, 20}));
  double stamp = 0;
  // A report for a kept image marks it.
  EXPECT_EQ(s.addReport({101.0, 0.5f, "crack"}, &stamp), Report::kMarkedSelected);
  EXPECT_DOUBLE_EQ(stamp, 101.0);
  // A report after its image, which was not kept, within the window: kept now.
  EXPECT_EQ(s.addReport({101.3 + 1e-4, 0.9f, "corrosion"}, &stamp), Report::kSelectedHeld);
  EXPECT_NEAR(stamp, 101.3, 1e-9);
  // The same image again: now marked.
  EXPECT_EQ(s.addReport({101.3, 0.2f, "pitting"}, &stamp), Report::kMarkedSelected);
  ASSERT_NE(s.reportsFor(stamp), nullptr);
  EXPECT_EQ(s.reportsFor(stamp)->size(), 2u);
  // Older than the window (newest image 102.4): too late.
  EXPECT_EQ(s.addReport({100.1, 0.9f, "crack"}), Report::kTooLate);
  // Before its image: it waits, and the image is kept when it comes.
  EXPECT_EQ(s.addReport({102.7, 0.8f, "dent"}), Report::kWaiting);
  EXPECT_EQ(s.addImage(102.5), Decision::kHeld);
  EXPECT_EQ(s.addImage(102.6), Decision::kHeld);
  EXPECT_EQ(s.addImage(102.7), Decision::kSelectedByReport);
  // A report that no image ever matches is dropped after the window.
  EXPECT_EQ(s.addReport({102.75, 0.8f, "dent"}), Report::kWaiting);
  for (int i = 28; i < 60; ++i) s.addImage(100.0 + 0.1 * i);
  EXPECT_EQ(s.addReport({std::numeric_limits<double>::quiet_NaN(), 0.5f, "x"}), Report::kInvalid);
  const auto& c = s.counters();
  EXPECT_EQ(c.images, 25u + 3u + 32u);
  EXPECT_EQ(c.selected, 6u);  // 0, 10, 20, 30, 40, 50 of the plain count
  EXPECT_EQ(c.selected_by_report, 2u);
  EXPECT_EQ(c.reports, 6u);
  EXPECT_EQ(c.reports_too_late, 1u);
  EXPECT_EQ(c.reports_unmatched, 1u);
  EXPECT_EQ(c.reports_invalid, 1u);
  // Time going back starts over.
  EXPECT_EQ(s.addImage(50.0), Decision::kSelected);
  EXPECT_EQ(s.counters().restarts, 1u);
}

TEST(ImageSelector, EveryImageWithN1AndABadConfigurationIsRefused) {
  frames::FootprintConfig config;
  config.select_every = 1;
  frames::ImageSelector s(config);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(s.addImage(i), Decision::kSelected);
  config.select_every = 0;
  EXPECT_THROW(frames::ImageSelector{config}, std::invalid_argument);
  config = frames::FootprintConfig();
  config.lidar_axis_angle = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(frames::FootprintPipeline{config}, std::invalid_argument);
}

TEST(Footprint, OnAPlaneFromAMeshAndTheCornersWhereTheyMiss) {
  const common::TriangleMesh plane = groundPlane();
  const mesh::RayQuery query(plane);
  const double tilt = 30.0 * M_PI / 180.0;
  const frames::FootprintResult r = frames::computeFootprint(
      image(1.0, tiltedDown(tilt)), frames::FootprintConfig(), &query, nullptr);
  ASSERT_TRUE(r.ok()) << frames::failureName(r.failure);
  const frames::Footprint& f = r.footprint;
  EXPECT_EQ(f.source, frames::HitSource::kMesh);
  EXPECT_NEAR(f.distance, 10.0 / std::cos(tilt), 1e-4);
  EXPECT_NEAR(f.incidence, tilt, 1e-6);
  EXPECT_TRUE(f.hit.isApprox(Eigen::Vector3d(0, 10 * std::tan(tilt), 0), 1e-5)) << f.hit;
  EXPECT_TRUE(f.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-6));
  EXPECT_NEAR(f.resolution, 1000.0 * f.distance / (500.0 * std::cos(tilt)), 1e-6);
  // Corner rays: the top edge of the image looks further along +y.
  const double half_v = std::atan(240.0 / 500.0), half_u = 320.0 / 500.0;
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(f.corner_source[k], frames::CornerSource::kMesh);
    EXPECT_NEAR(f.outline[k].z(), 0.0, 1e-5);
  }
  const double far_y = 10 * std::tan(tilt + half_v), near_y = 10 * std::tan(tilt - half_v);
  EXPECT_NEAR(f.outline[0].y(), far_y, 1e-3);
  EXPECT_NEAR(f.outline[3].y(), near_y, 1e-3);
  EXPECT_LT(f.outline[0].x(), 0);  // top left is at -x (image x along +x)
  EXPECT_GT(f.outline[1].x(), 0);
  // The far corners: x = +-half_u times the depth along the optical axis.
  const double far_depth = 10.0 / std::cos(tilt + half_v) * std::cos(half_v);
  EXPECT_NEAR(f.outline[1].x(), half_u * far_depth, 1e-3);

  // A small plate: the centre hits it, the corners miss it and land on its plane.
  const common::TriangleMesh plate = groundPlane(1.0f);
  const mesh::RayQuery small(plate);
  const frames::FootprintResult p = frames::computeFootprint(
      image(1.0, tiltedDown(0.0)), frames::FootprintConfig(), &small, nullptr);
  ASSERT_TRUE(p.ok());
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(p.footprint.corner_source[k], frames::CornerSource::kPlane);
    EXPECT_NEAR(p.footprint.outline[k].z(), 0.0, 1e-9);
    EXPECT_NEAR(std::abs(p.footprint.outline[k].x()), 320.0 / 500.0 * 10.0, 1e-6);
    EXPECT_NEAR(std::abs(p.footprint.outline[k].y()), 240.0 / 500.0 * 10.0, 1e-6);
  }
  // Looking at the horizon: the top corners point away from the plane (NaN).
  const frames::FootprintResult h = frames::computeFootprint(
      image(1.0, tiltedDown(75.0 * M_PI / 180.0)), frames::FootprintConfig(), &query, nullptr);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h.footprint.corner_source[0], frames::CornerSource::kNone);
  EXPECT_TRUE(std::isnan(h.footprint.outline[0].x()));
  EXPECT_EQ(h.footprint.corner_source[3], frames::CornerSource::kMesh);
}

// LiDAR points round the axis on a plane at 60 degrees incidence, sampled
// unevenly: the camera at the origin looks along +z at the plane
// z = 10 + y tan(60 deg), whose far side (+y) holds most of the points. A point
// on the ray (a, b, 1) lies at depth 10 / (1 - b tan(60 deg)) along the axis.
TEST(Footprint, FromLidarPointsUnevenlyOnATiltedPlaneTheAxisMeetsItsPlane) {
  const double tilt = 60.0 * M_PI / 180.0, k = std::tan(tilt);
  auto on_plane = [&](double a, double b) {
    const double z = 10.0 / (1.0 - b * k);
    return Eigen::Vector3f(static_cast<float>(a * z), static_cast<float>(b * z),
                           static_cast<float>(z));
  };
  // 3 points on the near side (b = -0.02), 5 at b = 0.01 and 6 at b = 0.02:
  // the median (the 8th of 14 by depth) is on the line b = 0.01, at
  // 10 / (1 - 0.01 tan 60) = 10.1763 m, 17.6 cm too deep.
  std::vector<Eigen::Vector3f> points;
  for (double a : {-0.01, 0.0, 0.01}) points.push_back(on_plane(a, -0.02));
  for (double a : {-0.02, -0.01, 0.0, 0.01, 0.02}) points.push_back(on_plane(a, 0.01));
  for (double a : {-0.025, -0.015, -0.005, 0.005, 0.015, 0.025})
    points.push_back(on_plane(a, 0.02));
  const double median = 10.0 / (1.0 - 0.01 * k);
  ASSERT_NEAR(median - 10.0, 0.1763, 1e-4);
  // And two returns off a rail 2 m in front of the plane, inside the cone.
  std::vector<Eigen::Vector3f> with_rail = points;
  with_rail.emplace_back(0.05f, -0.1f, 8.0f);
  with_rail.emplace_back(0.10f, -0.1f, 8.0f);

  frames::FootprintImage im = image(1.0, Eigen::Isometry3d::Identity());
  const frames::FootprintConfig config;
  for (const std::vector<Eigen::Vector3f>* cloud : {&points, &with_rail}) {
    const frames::FootprintResult r = frames::computeFootprint(im, config, nullptr, cloud);
    ASSERT_TRUE(r.ok()) << frames::failureName(r.failure);
    const frames::Footprint& f = r.footprint;
    EXPECT_EQ(f.source, frames::HitSource::kLidar);
    EXPECT_EQ(f.lidar_points, cloud->size());
    EXPECT_TRUE(f.lidar_plane);
    EXPECT_NEAR(f.distance, 10.0, 1e-4) << "the median was " << median;
    EXPECT_LT((f.hit - Eigen::Vector3d(0, 0, 10)).norm(), 1e-4) << f.hit.transpose();
    EXPECT_LT((f.normal - Eigen::Vector3d(0, std::sin(tilt), -std::cos(tilt))).norm(), 1e-4)
        << f.normal.transpose();
    EXPECT_NEAR(f.incidence, tilt, 1e-4);
  }

  // One scan line only (b = 0.01): no plane fits, the median is kept and said so.
  const std::vector<Eigen::Vector3f> line(points.begin() + 3, points.begin() + 8);
  const frames::FootprintResult r = frames::computeFootprint(im, config, nullptr, &line);
  ASSERT_TRUE(r.ok()) << frames::failureName(r.failure);
  EXPECT_FALSE(r.footprint.lidar_plane);
  EXPECT_NEAR(r.footprint.distance, median, 1e-4);
  EXPECT_TRUE(r.footprint.normal.isApprox(Eigen::Vector3d(0, 0, -1), 1e-9));
}

TEST(Footprint, BadInputGivesAReasonNotACrash) {
  const mesh::RayQuery query(groundPlane());
  const frames::FootprintConfig config;
  Eigen::Isometry3d nan_pose = tiltedDown(0.0);
  nan_pose.translation().y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(frames::computeFootprint(image(1, nan_pose), config, &query, nullptr).failure,
            frames::FootprintFailure::kBadPose);
  Eigen::Isometry3d sheared = tiltedDown(0.0);
  sheared.linear()(0, 1) = 0.3;
  EXPECT_EQ(frames::computeFootprint(image(1, sheared), config, &query, nullptr).failure,
            frames::FootprintFailure::kBadPose);
  frames::FootprintImage no_camera = image(1, tiltedDown(0.0));
  no_camera.camera = frames::CameraModel();
  EXPECT_EQ(frames::computeFootprint(no_camera, config, &query, nullptr).failure,
            frames::FootprintFailure::kBadCamera);
  EXPECT_EQ(frames::computeFootprint(image(1, tiltedDown(0.0)), config, nullptr, nullptr).failure,
            frames::FootprintFailure::kNoDepthSource);
  // Looking up: the centre ray misses the mesh.
  EXPECT_EQ(frames::computeFootprint(image(1, tiltedDown(M_PI)), config, &query, nullptr).failure,
            frames::FootprintFailure::kMeshMissed);
  // LiDAR points, none near the optical axis (all 10 deg off it).
  std::vector<Eigen::Vector3f> off_axis;
  for (int i = 0; i < 100; ++i) {
    const double a = 2 * M_PI * i / 100.0;
    const double r = 10 * std::tan(10.0 * M_PI / 180.0);
    off_axis.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)),
                          0.0f);
  }
  const frames::FootprintResult none =
      frames::computeFootprint(image(1, tiltedDown(0.0)), config, nullptr, &off_axis);
  EXPECT_EQ(none.failure, frames::FootprintFailure::kNoLidarPoints);
  EXPECT_EQ(none.footprint.lidar_points, 0u);
  const std::vector<Eigen::Vector3f> empty;
  EXPECT_EQ(frames::computeFootprint(image(1, tiltedDown(0.0)), config, nullptr, &empty).failure,
            frames::FootprintFailure::kNoLidarPoints);
  // An empty mesh cannot be queried at all.
  EXPECT_THROW(mesh::RayQuery{common::TriangleMesh()}, std::invalid_argument);

  // The pipeline counts each reason and carries on.
  frames::FootprintConfig every;
  every.select_every = 1;
  frames::FootprintPipeline pipeline(every);
  pipeline.setMesh(&query);
  EXPECT_FALSE(pipeline.addImage(image(1.0, nan_pose)).kept);
  EXPECT_FALSE(pipeline.addImage(no_camera).kept);  // stamp 1.0 again: not a restart
  EXPECT_FALSE(pipeline.addImage(image(1.2, tiltedDown(M_PI))).kept);
  frames::FootprintImage nan_stamp = image(1.3, tiltedDown(0.0));
  nan_stamp.stamp = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(pipeline.addImage(nan_stamp).kept);
  EXPECT_TRUE(pipeline.addImage(image(1.4, tiltedDown(0.0))).kept);
  pipeline.setMesh(nullptr);
  EXPECT_FALSE(pipeline.addImage(image(1.5, tiltedDown(0.0)), &off_axis).kept);
  EXPECT_FALSE(pipeline.addImage(image(1.6, tiltedDown(0.0))).kept);
  const auto& c = pipeline.counters();
  EXPECT_EQ(c.images, 7u);
  EXPECT_EQ(c.footprints, 1u);
  EXPECT_EQ(c.skipped_bad_pose, 2u);
  EXPECT_EQ(c.skipped_bad_camera, 1u);
  EXPECT_EQ(c.skipped_mesh_missed, 1u);
  EXPECT_EQ(c.skipped_no_lidar_points, 1u);
  EXPECT_EQ(c.skipped_no_depth, 1u);
}

TEST(FootprintPipeline, ReportsMarkFootprintsAndKeepImagesThatWereNotSelected) {
  const mesh::RayQuery query(groundPlane());
  frames::FootprintConfig config;
  config.select_every = 5;
  frames::FootprintPipeline p(config);
  p.setMesh(&query);
  // 10 Hz images; a report for image 3 (not selected) comes with image 6.
  for (int i = 0; i < 6; ++i) p.addImage(image(10.0 + 0.1 * i, tiltedDown(0.01 * i)));
  ASSERT_EQ(p.footprints().size(), 2u);  // images 0 and 5
  EXPECT_FALSE(p.footprints()[0].defect);
  const frames::FootprintPipeline::Outcome late = p.addReport({10.3, 0.7f, "corrosion"});
  ASSERT_TRUE(late.kept);
  ASSERT_EQ(p.footprints().size(), 3u);
  // In stamp order, red (a defect) with its score and label.
  const frames::Footprint& f = p.footprints()[1];
  EXPECT_NEAR(f.stamp, 10.3, 1e-9);
  EXPECT_TRUE(f.defect);
  EXPECT_TRUE(f.selected_by_report);
  EXPECT_FLOAT_EQ(f.score, 0.7f);
  EXPECT_EQ(f.label, "corrosion");
  EXPECT_EQ(f.sequence, 3u);
  // A second, stronger report on a selected image takes its score and label.
  p.addReport({10.0, 0.4f, "pitting"});
  p.addReport({10.0, 0.95f, "crack"});
  p.addReport({10.0, 0.5f, "dent"});
  EXPECT_TRUE(p.footprints()[0].defect);
  EXPECT_FALSE(p.footprints()[0].selected_by_report);
  EXPECT_FLOAT_EQ(p.footprints()[0].score, 0.95f);
  EXPECT_EQ(p.footprints()[0].label, "crack");
  // A report before its image.
  EXPECT_FALSE(p.addReport({10.7, 0.6f, "crack"}).kept);
  p.addImage(image(10.6, tiltedDown(0.0)));
  EXPECT_TRUE(p.addImage(image(10.7, tiltedDown(0.0))).kept);
  EXPECT_TRUE(p.footprints().back().defect);
  // Too late: image 8 was not kept and is 2 s old by the time it is named.
  for (int i = 8; i < 40; ++i) p.addImage(image(10.0 + 0.1 * i, tiltedDown(0.0)));
  EXPECT_FALSE(p.addReport({10.8, 0.9f, "crack"}).kept);
  EXPECT_EQ(p.selector().counters().reports_too_late, 1u);
  EXPECT_EQ(p.counters().images, 40u);
  // 0, 5, 10, ..., 35 and the images 3 and 7 named by reports.
  EXPECT_EQ(p.footprints().size(), 8u + 2u);
  EXPECT_EQ(p.counters().footprints, 10u);
  // 30 images not kept; those of the last 2 s (19 to 39 but for 20, 25, 30
  // and 35) are still held.
  EXPECT_EQ(p.counters().skipped_not_kept, 30u - 17u);
  for (size_t i = 1; i < p.footprints().size(); ++i) {
    EXPECT_LT(p.footprints()[i - 1].stamp, p.footprints()[i].stamp);
  }
}

TEST(Footprint, WritersRoundTripField_by_field) {
  const mesh::RayQuery query(groundPlane(2.0f));
  frames::FootprintConfig config;
  config.select_every = 2;
  frames::FootprintPipeline p(config);
  p.setMesh(&query);
  for (int i = 0; i < 6; ++i) p.addImage(image(1e9 + 0.1 * i, tiltedDown(0.03 * i)));
  p.addReport({1e9 + 0.1, 0.25f, "coating, \"blistered\""});
  ASSERT_EQ(p.footprints().size(), 4u);
  test::TempDir dir;
  frames::writeFootprintsCsv(dir.file("footprints.csv"), p.footprints());
  const std::vector<frames::Footprint> back = frames::readFootprintsCsv(dir.file("footprints.csv"));
  ASSERT_EQ(back.size(), p.footprints().size());
  size_t plane_corners = 0;
  for (size_t i = 0; i < back.size(); ++i) {
    const frames::Footprint& a = p.footprints()[i];
    const frames::Footprint& b = back[i];
    EXPECT_EQ(a.sequence, b.sequence);
    EXPECT_NEAR(a.stamp, b.stamp, 1e-6);
    EXPECT_EQ(a.image_file, b.image_file);
    EXPECT_EQ(a.source, b.source);
    EXPECT_LT((a.camera_position - b.camera_position).norm(), 1e-6);
    EXPECT_LT(a.camera_orientation.angularDistance(b.camera_orientation), 1e-7);
    EXPECT_LT((a.hit - b.hit).norm(), 1e-6);
    EXPECT_LT((a.normal - b.normal).norm(), 2e-8);
    EXPECT_NEAR(a.distance, b.distance, 1e-6);
    EXPECT_NEAR(a.incidence, b.incidence, 1e-8);
    EXPECT_NEAR(a.resolution, b.resolution, 1e-5);
    EXPECT_EQ(a.lidar_points, b.lidar_points);
    EXPECT_EQ(a.lidar_plane, b.lidar_plane);
    EXPECT_EQ(a.defect, b.defect);
    EXPECT_NEAR(a.score, b.score, 1e-6);
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.selected_by_report, b.selected_by_report);
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(a.corner_source[k], b.corner_source[k]);
      plane_corners += b.corner_source[k] == frames::CornerSource::kPlane;
      if (a.corner_source[k] == frames::CornerSource::kNone) {
        EXPECT_TRUE(std::isnan(b.outline[k].x()));
      } else {
        EXPECT_LT((a.outline[k] - b.outline[k]).norm(), 2e-6);
      }
    }
  }
  EXPECT_GT(plane_corners, 0u);  // the 4 m plate is smaller than the views
  EXPECT_EQ(back[1].label, "coating, \"blistered\"");
  EXPECT_TRUE(back[1].selected_by_report);

  frames::writeFootprintsJson(dir.file("footprints.json"), p.footprints(), p.counters());
  const std::string json = test::readText(dir.file("footprints.json"));
  EXPECT_NE(json.find("\"frame\": \"hull\""), std::string::npos);
  EXPECT_NE(json.find("\"label\": \"coating, \\\"blistered\\\"\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"images\": 6"), std::string::npos);
  EXPECT_NE(json.find("\"footprints\": 4"), std::string::npos);
  // One object per footprint, in order, with its stamp and source.
  size_t at = 0;
  for (const frames::Footprint& f : p.footprints()) {
    at = json.find("\"sequence\": " + std::to_string(f.sequence), at);
    ASSERT_NE(at, std::string::npos);
    const size_t stamp = json.find("\"stamp\": ", at);
    EXPECT_NEAR(std::strtod(json.c_str() + stamp + 9, nullptr), f.stamp, 1e-6);
    const size_t distance = json.find("\"distance\": ", at);
    EXPECT_NEAR(std::strtod(json.c_str() + distance + 12, nullptr), f.distance, 1e-6);
    EXPECT_EQ(json.compare(json.find("\"source\": ", at) + 10, 6, "\"mesh\""), 0);
  }
  // A file that is not a footprints CSV.
  test::writeText(dir.file("bad.csv"), "a,b,c\n1,2,3\n");
  EXPECT_THROW(frames::readFootprintsCsv(dir.file("bad.csv")), common::FormatError);
  EXPECT_THROW(frames::readFootprintsCsv(dir.file("missing.csv")), common::IoError);
}

// ---------------------------------------------------------------------------
// The simulated MAV survey: its camera poses along the mission, the true hull.

class SimulatedFootprints : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    config_ = new sim::SurveyConfig();
    world_ = new sim::World(sim::makeWorld(*config_));
    caster_ = new sim::RayCaster(*world_);
    caster_->setState(world_->earth_T_hull, world_->water_level);
    // The model: the same hull meshed at half the resolution.
    sim::HullWorldConfig coarse = config_->hull;
    coarse.stations /= 2;
    coarse.levels /= 2;
    model_ = new common::TriangleMesh(sim::makeHullWorld(coarse).structure.mesh);
  }
  static void TearDownTestSuite() {
    delete model_;
    delete caster_;
    delete world_;
    delete config_;
  }

  struct View {
    double stamp;
    Eigen::Isometry3d earth_T_base;
    Eigen::Isometry3d hull_T_camera;
    Eigen::Vector3d true_hit;  ///< in hull
    double incidence;          ///< rad, of the centre ray on the true hull
    sim::Material material;    ///< what the centre ray meets
  };

  // Camera poses along the mission, once per `step` s, whose centre ray meets
  // the hull (not the quay or the water) within `range` m; the mission's own
  // standoff unless one is given.
  static std::vector<View> views(double step, double standoff = 0.0, double range = 30.0) {
    sim::MissionConfig m = config_->mission;
    if (standoff > 0) m.standoff = standoff;
    const sim::WaypointTrajectory mission =
        sim::mavMission(*world_, config_->hull, config_->tank, m, config_->start_time);
    const Eigen::Isometry3d hull_T_earth = world_->earth_T_hull.inverse();
    std::vector<View> out;
    for (double t = mission.startTime(); t < mission.endTime(); t += step) {
      View v;
      v.stamp = t;
      v.earth_T_base = mission.state(t).pose;
      const Eigen::Isometry3d earth_T_camera = v.earth_T_base * config_->mav_T_camera;
      const Eigen::Vector3d ray = earth_T_camera.linear() * Eigen::Vector3d::UnitZ();
      const sim::RayHit hit =
          caster_->cast(earth_T_camera.translation(), ray, 0.05, range, sim::WaterMode::kStop);
      if (!hit.hit || !hit.on_structure) continue;
      v.hull_T_camera = hull_T_earth * earth_T_camera;
      v.true_hit = hit.local_point;
      v.incidence = std::acos(std::clamp(-ray.dot(hit.normal), -1.0, 1.0));
      v.material = hit.material;
      out.push_back(v);
    }
    return out;
  }

  // The sweep from where the MAV hovers at the view, in `hull` (the caller's transform).
  static std::vector<Eigen::Vector3f> sweepInHull(const sim::LidarSimulator& lidar, const View& v,
                                                  uint32_t seed) {
    const Eigen::Isometry3d earth_T_lidar = v.earth_T_base * config_->mav_T_lidar;
    const common::PointCloud sweep = lidar.sweep(
        v.stamp, [&](double) { return earth_T_lidar; }, seed);
    std::vector<Eigen::Vector3f> points;
    const Eigen::Isometry3f hull_T_lidar =
        (world_->earth_T_hull.inverse() * earth_T_lidar).cast<float>();
    for (size_t i = 0; i < sweep.size(); ++i) {
      if (sweep.isValid(i)) points.push_back(hull_T_lidar * sweep.points[i]);
    }
    return points;
  }

  static frames::CameraModel camera() { return config_->mav_camera.model(); }

  static sim::SurveyConfig* config_;
  static sim::World* world_;
  static sim::RayCaster* caster_;
  static common::TriangleMesh* model_;
};

sim::SurveyConfig* SimulatedFootprints::config_ = nullptr;
sim::World* SimulatedFootprints::world_ = nullptr;
sim::RayCaster* SimulatedFootprints::caster_ = nullptr;
common::TriangleMesh* SimulatedFootprints::model_ = nullptr;

TEST_F(SimulatedFootprints, WithTheMeshTheyLandWithin10cmOfTheTrueHit) {
  const std::vector<View> all = views(1.0);
  ASSERT_GT(all.size(), 50u);
  const mesh::RayQuery query(*model_);
  frames::FootprintConfig config;
  config.select_every = 1;
  frames::FootprintPipeline p(config);
  p.setMesh(&query);
  double worst = 0;
  for (const View& v : all) {
    frames::FootprintImage image;
    image.stamp = v.stamp;
    image.hull_T_camera = v.hull_T_camera;
    image.camera = camera();
    const frames::FootprintPipeline::Outcome o = p.addImage(image);
    ASSERT_TRUE(o.kept) << v.stamp << ": " << frames::failureName(o.failure);
    EXPECT_EQ(o.footprint->source, frames::HitSource::kMesh);
    const double error = (o.footprint->hit - v.true_hit).norm();
    worst = std::max(worst, error);
    EXPECT_LT(error, 0.10) << "at " << v.stamp << ", " << o.footprint->distance << " m away";
    EXPECT_NEAR(o.footprint->distance, (v.true_hit - v.hull_T_camera.translation()).norm(), 0.10);
  }
  EXPECT_EQ(p.counters().with_mesh, all.size());
  RecordProperty("worst_error_mm", static_cast<int>(1000 * worst));
}

TEST_F(SimulatedFootprints, FromALidarSweepTheyLandWithin10cmOfTheTrueHit) {
  const std::vector<View> all = views(4.0);
  ASSERT_GT(all.size(), 15u);
  const sim::LidarSimulator lidar(*caster_, config_->lidar);
  frames::FootprintConfig config;
  config.select_every = 1;
  frames::FootprintPipeline p(config);
  size_t placed = 0;
  double worst = 0;
  uint32_t seed = 1;
  for (const View& v : all) {
    const std::vector<Eigen::Vector3f> points = sweepInHull(lidar, v, seed++);
    frames::FootprintImage image;
    image.stamp = v.stamp;
    image.hull_T_camera = v.hull_T_camera;
    image.camera = camera();
    const frames::FootprintPipeline::Outcome o = p.addImage(image, &points);
    if (!o.kept) {
      // Only a view with no return near its axis may go without a footprint.
      EXPECT_EQ(o.failure, frames::FootprintFailure::kNoLidarPoints) << v.stamp;
      continue;
    }
    ++placed;
    EXPECT_EQ(o.footprint->source, frames::HitSource::kLidar);
    EXPECT_GE(o.footprint->lidar_points, config.lidar_min_points);
    const double error = (o.footprint->hit - v.true_hit).norm();
    worst = std::max(worst, error);
    EXPECT_LT(error, 0.10) << "at " << v.stamp << ", " << o.footprint->distance << " m away, "
                           << o.footprint->lidar_points << " points";
    EXPECT_LT(o.footprint->incidence, M_PI / 2);
  }
  EXPECT_GT(placed, all.size() * 9 / 10);
  EXPECT_EQ(p.counters().with_lidar, placed);
  EXPECT_EQ(p.counters().skipped_no_lidar_points, all.size() - placed);
  RecordProperty("worst_error_mm", static_cast<int>(1000 * worst));
}

// At every standoff the camera is flown at, 3 m to 20 m: the cone of LiDAR
// points round the axis widens with range (0.7 m across at 10 m), over the
// curved and flared parts of the hull too.
TEST_F(SimulatedFootprints, FromALidarSweepAtEveryStandoffWithin10cmOfTheTrueHit) {
  const sim::LidarSimulator lidar(*caster_, config_->lidar);
  frames::FootprintConfig config;
  uint32_t seed = 100;
  for (const double standoff : {3.0, 7.0, 12.0, 20.0}) {
    const std::vector<View> all = views(1.0, standoff, 45.0);
    ASSERT_GT(all.size(), 8u) << standoff;
    size_t placed = 0, planes = 0, sampled = 0;
    double worst = 0, sum = 0;
    for (const View& v : all) {
      const std::vector<Eigen::Vector3f> points = sweepInHull(lidar, v, seed++);
      // Only where the beams sampled the surface round the true hit (within
      // half the cone's radius): a centre ray that just catches a thin edge
      // (the deck's, seen edge-on) meets what the beams, 0.7 degrees apart,
      // miss; they return from what lies beyond.
      const double radius = 0.5 * std::tan(config.lidar_axis_angle) *
                            (v.true_hit - v.hull_T_camera.translation()).norm();
      size_t around = 0;
      for (const Eigen::Vector3f& p : points)
        around += (p.cast<double>() - v.true_hit).norm() < radius;
      if (around < config.lidar_min_points) continue;
      ++sampled;
      frames::FootprintImage image;
      image.stamp = v.stamp;
      image.hull_T_camera = v.hull_T_camera;
      image.camera = camera();
      const frames::FootprintResult r = frames::computeFootprint(image, config, nullptr, &points);
      if (!r.ok()) {
        EXPECT_EQ(r.failure, frames::FootprintFailure::kNoLidarPoints) << v.stamp;
        continue;
      }
      ++placed;
      const frames::Footprint& f = r.footprint;
      if (f.lidar_plane) ++planes;
      const double error = (f.hit - v.true_hit).norm();
      worst = std::max(worst, error);
      sum += error;
      EXPECT_LT(error, 0.10) << "standoff " << standoff << " at " << v.stamp << ", " << f.distance
                             << " m away (truly "
                             << (v.true_hit - v.hull_T_camera.translation()).norm() << " m at "
                             << v.incidence << " rad, material " << static_cast<int>(v.material)
                             << "), " << f.lidar_points << " points, "
                             << (f.lidar_plane ? "plane" : "median") << ", camera at "
                             << v.hull_T_camera.translation().transpose();
    }
    EXPECT_GT(sampled, all.size() * 9 / 10) << standoff;
    EXPECT_GT(placed, sampled * 9 / 10) << standoff;
    EXPECT_GT(planes, placed * 9 / 10) << standoff;
    std::printf(
        "standoff %4.1f m: %zu views, %zu sampled, %zu placed, %zu on a plane, mean %.3f m, "
        "worst %.3f m\n",
        standoff, all.size(), sampled, placed, planes, placed ? sum / placed : 0.0, worst);
    RecordProperty("worst_error_mm_at_" + std::to_string(static_cast<int>(standoff)) + "m",
                   static_cast<int>(1000 * worst));
  }
}

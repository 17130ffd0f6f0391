// Alignment of a cloud to a mesh: known 6-DoF transforms of samples of the
// simulated hull, small and large (the coarse step), with noise and outliers.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "hull_modelling/mesh/align.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling;

namespace {

struct Case {
  sim::World world = sim::makeHullWorld();
  mesh::ClosestPointQuery query{world.structure.mesh};
};

const Case& hull() {
  static const Case c;
  return c;
}

/// Surface samples of the hull in `hull`, moved into a frame whose pose in the
/// model is model_T_cloud, with Gaussian noise and a share of random outliers.
std::vector<Eigen::Vector3f> cloudOf(const Eigen::Isometry3d& model_T_cloud, bool starboard_only,
                                     double noise, double outlier_fraction) {
  const common::PointCloud s = sim::sampleSurface(hull().world.structure, 0.35, 7);
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, noise > 0.0 ? noise : 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::AlignedBox3d& box = hull().world.structure_box;
  const Eigen::Isometry3d cloud_T_model = model_T_cloud.inverse();
  std::vector<Eigen::Vector3f> out;
  for (size_t i = 0; i < s.size(); ++i) {
    // The side a station across the basin sees: starboard (-y) and the deck.
    if (starboard_only && s.normals[i].y() > 0.1f && s.normals[i].z() < 0.9f) continue;
    Eigen::Vector3d p = s.points[i].cast<double>();
    if (noise > 0.0) p += noise * Eigen::Vector3d(g(rng), g(rng), g(rng));
    if (u(rng) < outlier_fraction) {
      p = box.min() + (box.max() - box.min()).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    }
    out.push_back((cloud_T_model * p).cast<float>());
  }
  return out;
}

Eigen::Isometry3d pose(double x, double y, double z, double roll_deg, double pitch_deg,
                       double yaw_deg) {
  const double d = M_PI / 180.0;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = mesh::fromRollPitchYaw(roll_deg * d, pitch_deg * d, yaw_deg * d);
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

}  // namespace

TEST(Align, RollPitchYawRoundTrip) {
  const Eigen::Matrix3d r = mesh::fromRollPitchYaw(0.1, -0.2, 2.5);
  EXPECT_TRUE(mesh::rollPitchYaw(r).isApprox(Eigen::Vector3d(0.1, -0.2, 2.5), 1e-12));
  EXPECT_TRUE(r.isApprox(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                         Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                         Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix()));
}

TEST(Align, RecoversASmallKnownTransform) {
  const Eigen::Isometry3d truth = pose(0.8, -0.5, 0.3, 2.0, -1.5, 4.0);
  const std::vector<Eigen::Vector3f> cloud = cloudOf(truth, false, 0.0, 0.0);
  mesh::AlignConfig config;
  config.threads = 2;
  const mesh::AlignResult r = mesh::alignToMesh(cloud, hull().world.structure.mesh, hull().query,
                                                Eigen::Isometry3d::Identity(), config);
  EXPECT_TRUE(r.converged);
  EXPECT_FALSE(r.coarse_used);
  EXPECT_LT((r.transform.translation() - truth.translation()).norm(), 0.005)
      << r.transform.translation().transpose();
  EXPECT_LT(rotationErrorDeg(r.transform, truth), 0.01);
  EXPECT_LT(r.rms, 0.005);
  EXPECT_GT(r.inlier_fraction, 0.99);
}

TEST(Align, IsRobustToNoiseAndOutliersOnAPartialView) {
  const Eigen::Isometry3d truth = pose(-0.4, 0.6, -0.2, -1.0, 0.5, -3.0);
  const std::vector<Eigen::Vector3f> cloud = cloudOf(truth, true, 0.01, 0.1);
  mesh::AlignConfig config;
  config.threads = 2;
  for (mesh::RobustKernel kernel : {mesh::RobustKernel::kCauchy, mesh::RobustKernel::kHuber}) {
    config.kernel = kernel;
    const mesh::AlignResult r = mesh::alignToMesh(cloud, hull().world.structure.mesh, hull().query,
                                                  Eigen::Isometry3d::Identity(), config);
    EXPECT_LT((r.transform.translation() - truth.translation()).norm(), 0.02)
        << r.transform.translation().transpose();
    EXPECT_LT(rotationErrorDeg(r.transform, truth), 0.05);
    EXPECT_GT(r.inlier_fraction, 0.8);
    EXPECT_LT(r.inlier_fraction, 0.97);  // the outliers are recognised
  }
}

TEST(Align, TheCoarseStepRecoversALargeOffset) {
  // Tens of metres and a quarter turn of yaw off, as a survey grid frame would be.
  const Eigen::Isometry3d truth = pose(35.0, -60.0, 4.0, 1.0, -0.5, 100.0);
  const std::vector<Eigen::Vector3f> cloud = cloudOf(truth, true, 0.005, 0.02);
  mesh::AlignConfig config;
  config.threads = 2;
  const mesh::AlignResult r = mesh::alignToMesh(cloud, hull().world.structure.mesh, hull().query,
                                                Eigen::Isometry3d::Identity(), config);
  EXPECT_TRUE(r.coarse_used);
  EXPECT_LT(r.initial_fraction, 0.1);
  EXPECT_LT((r.transform.translation() - truth.translation()).norm(), 0.02)
      << r.transform.translation().transpose();
  EXPECT_LT(rotationErrorDeg(r.transform, truth), 0.05);

  // Plain ICP from the same start does not get there.
  config.coarse = false;
  const mesh::AlignResult plain = mesh::alignToMesh(
      cloud, hull().world.structure.mesh, hull().query, Eigen::Isometry3d::Identity(), config);
  EXPECT_FALSE(plain.coarse_used);
  EXPECT_GT((plain.transform.translation() - truth.translation()).norm(), 1.0);
}

TEST(Align, RejectsBadInput) {
  const std::vector<Eigen::Vector3f> nan_only(10, Eigen::Vector3f::Constant(std::nanf("")));
  EXPECT_THROW(mesh::alignToMesh(nan_only, hull().world.structure.mesh, hull().query),
               std::invalid_argument);
  mesh::AlignConfig bad;
  bad.voxel_sizes = {0.5, -1.0};
  const std::vector<Eigen::Vector3f> one(1, Eigen::Vector3f::Zero());
  EXPECT_THROW(mesh::alignToMesh(one, hull().world.structure.mesh, hull().query,
                                 Eigen::Isometry3d::Identity(), bad),
               std::invalid_argument);
  EXPECT_THROW(mesh::parseRobustKernel("l2"), std::invalid_argument);
}

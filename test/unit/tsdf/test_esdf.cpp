#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "hull_modelling/tsdf/esdf.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"

using namespace hull_modelling;
using namespace hull_modelling::tsdf;
using Eigen::Vector3f;

namespace {

using Sdf = std::function<float(const Vector3f&)>;

// Observes every voxel whose centre lies in [lo, hi] with the analytic distance
// truncated at `trunc_voxels`, as a TSDF with carving would see it.
void fillLayer(TsdfLayer* layer, const Sdf& sdf, const Vector3f& lo, const Vector3f& hi,
               float trunc_voxels = 3.0f) {
  const float trunc = trunc_voxels * layer->voxelSize();
  const Index3 g0 = layer->globalIndexOf(lo), g1 = layer->globalIndexOf(hi);
  for (int z = g0.z(); z <= g1.z(); ++z) {
    for (int y = g0.y(); y <= g1.y(); ++y) {
      for (int x = g0.x(); x <= g1.x(); ++x) {
        const Index3 g(x, y, z);
        const Vector3f c = layer->voxelCentre(g);
        if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
        TsdfVoxel* v = layer->voxel(g, true);
        v->distance = std::clamp(sdf(c), -trunc, trunc);
        v->weight = 1.0f;
        layer->block(layer->blockIndexOfGlobal(g))->markUpdated();
      }
    }
  }
}

struct Plane {
  Vector3f normal;  // unit
  float offset;     // normal . p = offset on the plane
  float sdf(const Vector3f& p) const { return normal.dot(p) - offset; }
};

struct Sphere {
  Vector3f centre;
  float radius;
  float sdf(const Vector3f& p) const { return (p - centre).norm() - radius; }
  std::optional<float> hit(const Vector3f& o, const Vector3f& d) const {
    const Vector3f oc = o - centre;
    const float b = d.dot(oc);
    const float disc = b * b - (oc.squaredNorm() - radius * radius);
    if (disc < 0.0f) return std::nullopt;
    const float t = -b - std::sqrt(disc);
    if (t <= 0.0f) return std::nullopt;
    const Vector3f n = (o + t * d - centre) / radius;
    if (-d.dot(n) < std::cos(1.3f)) return std::nullopt;  // grazing returns are lost
    return t;
  }
};

struct Box {
  Vector3f centre, half;
  float sdf(const Vector3f& p) const {
    const Vector3f q = (p - centre).cwiseAbs() - half;
    return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f);
  }
};

struct Errors {
  size_t count = 0;
  float max_over = 0.0f;   // largest |d| - |D|
  float max_under = 0.0f;  // largest |D| - |d|
  size_t wrong_sign = 0;
};

// Compares the known, non-band voxels whose true distance has |D| in [lo, hi]
// and whose centre passes `keep` with the truth.
Errors compareWithTruth(const EsdfLayer& esdf, const Sdf& truth, float lo, float hi,
                        const std::function<bool(const Vector3f&)>& keep = nullptr) {
  Errors e;
  const int n = esdf.voxelsPerSide();
  for (const Index3& b : esdf.blockIndices()) {
    const EsdfBlock* block = esdf.block(b);
    for (int i = 0; i < n * n * n; ++i) {
      const EsdfVoxel& v = block->voxels()[i];
      if (!v.observed || v.fixed) continue;
      const Vector3f c = esdf.voxelCentre(b * n + Index3(i % n, (i / n) % n, i / (n * n)));
      const float d_true = truth(c);
      if (std::abs(d_true) < lo || std::abs(d_true) > hi || (keep && !keep(c))) continue;
      ++e.count;
      if ((v.distance < 0.0f) != (d_true < 0.0f)) ++e.wrong_sign;
      e.max_over = std::max(e.max_over, std::abs(v.distance) - std::abs(d_true));
      e.max_under = std::max(e.max_under, std::abs(d_true) - std::abs(v.distance));
    }
  }
  return e;
}

// Voxels whose parent is not a site of the same sign at the recorded distance, or
// whose distance is not the one through their parent.
size_t invalidParents(const EsdfLayer& esdf) {
  size_t bad = 0;
  const int n = esdf.voxelsPerSide();
  const float h = esdf.voxelSize();
  for (const Index3& b : esdf.blockIndices()) {
    const EsdfBlock* block = esdf.block(b);
    for (int i = 0; i < n * n * n; ++i) {
      const EsdfVoxel& v = block->voxels()[i];
      if (!v.observed || v.fixed || !v.has_parent) continue;
      const Index3 g = b * n + Index3(i % n, (i / n) % n, i / (n * n));
      const EsdfVoxel* site = esdf.voxel(g + v.parent.cast<int>());
      const float through = h * v.parent.cast<float>().norm() + v.site_distance;
      if (site == nullptr || !site->fixed || (site->distance < 0) != (v.distance < 0) ||
          std::abs(site->distance) != v.site_distance ||
          std::abs(std::abs(v.distance) - through) > 1e-5f) {
        ++bad;
      }
    }
  }
  return bad;
}

struct LayerDifference {
  size_t voxels = 0;          // voxels of a's blocks
  size_t state_mismatch = 0;  // observed, fixed or has_parent differ, or a block is missing
  size_t distance_mismatch = 0;
  size_t parent_mismatch = 0;  // the same distance from another site
  float max_distance_difference = 0.0f;
};

LayerDifference difference(const EsdfLayer& a, const EsdfLayer& b) {
  LayerDifference d;
  if (a.blockCount() != b.blockCount()) ++d.state_mismatch;
  for (const Index3& index : a.blockIndices()) {
    const EsdfBlock* x = a.block(index);
    const EsdfBlock* y = b.block(index);
    if (y == nullptr) {
      ++d.state_mismatch;
      continue;
    }
    for (size_t i = 0; i < x->voxels().size(); ++i) {
      const EsdfVoxel& u = x->voxels()[i];
      const EsdfVoxel& v = y->voxels()[i];
      ++d.voxels;
      if (u.observed != v.observed || u.fixed != v.fixed ||
          (u.observed && u.has_parent != v.has_parent)) {
        ++d.state_mismatch;
      } else if (u.observed) {
        d.max_distance_difference =
            std::max(d.max_distance_difference, std::abs(u.distance - v.distance));
        if (u.distance != v.distance) {
          ++d.distance_mismatch;
        } else if (u.has_parent && (u.parent != v.parent || u.site_distance != v.site_distance)) {
          ++d.parent_mismatch;
        }
      }
    }
  }
  return d;
}

// A full recomputation of the ESDF of `tsdf` into a fresh layer (flags kept).
EsdfLayer fullEsdf(const TsdfLayer& tsdf, const EsdfConfig& config) {
  TsdfLayer copy(tsdf.voxelSize(), tsdf.voxelsPerSide());
  for (const Index3& b : tsdf.blockIndices())
    copy.allocateBlock(b).voxels() = tsdf.block(b)->voxels();
  EsdfLayer esdf(copy);
  EsdfIntegrator integrator(&copy, &esdf, config);
  integrator.updateFromTsdf(false);
  return esdf;
}

// Incremental updates stay incremental however many blocks change.
EsdfConfig testConfig(float max_distance = 1.5f) {
  EsdfConfig config;
  config.max_distance = max_distance;
  config.full_update_fraction = 2.0f;
  return config;
}

// The two layers compared in `diff` are the same, to the bit.
void expectSame(const LayerDifference& diff) {
  EXPECT_EQ(diff.state_mismatch, 0u);
  EXPECT_EQ(diff.distance_mismatch, 0u);
  EXPECT_EQ(diff.parent_mismatch, 0u);
  EXPECT_EQ(diff.max_distance_difference, 0.0f);
}

const float kH = 0.1f;

}  // namespace

TEST(Esdf, InclinedPlaneDistancesAreEuclidean) {
  const Plane plane{Vector3f(0.25f, -0.15f, 1.0f).normalized(), 0.033f};
  TsdfLayer tsdf(kH, 8);
  fillLayer(
      &tsdf, [&](const Vector3f& p) { return plane.sdf(p); }, Vector3f(-2.5f, -2.5f, -1.2f),
      Vector3f(2.5f, 2.5f, 1.8f));
  EsdfLayer esdf(tsdf);
  EsdfIntegrator integrator(&tsdf, &esdf, testConfig());
  integrator.updateFromTsdf();
  EXPECT_EQ(esdf.blockCount(), tsdf.blockCount());
  // Away from the region's border, where the closest surface point is known.
  const auto inner = [](const Vector3f& c) {
    return std::abs(c.x()) < 1.4f && std::abs(c.y()) < 1.4f;
  };
  const Sdf truth = [&](const Vector3f& p) { return plane.sdf(p); };
  const Errors far = compareWithTruth(esdf, truth, 2.0f * kH, 1.2f, inner);
  EXPECT_GT(far.count, 10000u);
  EXPECT_EQ(far.wrong_sign, 0u);
  EXPECT_LE(far.max_over, 0.25f * kH);
  EXPECT_LE(far.max_under, 1e-5f);  // never below the true distance
  const Errors near = compareWithTruth(esdf, truth, 1.0f * kH, 2.0f * kH, inner);
  EXPECT_GT(near.count, 1000u);
  EXPECT_LE(near.max_over, 0.5f * kH);
  EXPECT_LE(near.max_under, 1e-5f);
  // Beyond max_distance the voxels are known and hold +-max_distance.
  const EsdfVoxel* high = esdf.voxel(esdf.globalIndexOf(Vector3f(0.1f, 0.2f, 1.75f)));
  ASSERT_NE(high, nullptr);
  ASSERT_TRUE(high->observed);
  EXPECT_FALSE(high->has_parent);
  EXPECT_EQ(high->distance, 1.5f);
  // The band holds the TSDF values.
  const Index3 band = esdf.globalIndexOf(Vector3f(0.0f, 0.0f, 0.04f));
  ASSERT_TRUE(esdf.voxel(band)->fixed);
  EXPECT_EQ(esdf.voxel(band)->distance, tsdf.voxel(band)->distance);
}

TEST(Esdf, SphereDistancesAreEuclideanInsideAndOutside) {
  const Sphere sphere{Vector3f(0.021f, -0.034f, 0.012f), 1.0f};
  TsdfLayer tsdf(kH, 8);
  const Sdf truth = [&](const Vector3f& p) { return sphere.sdf(p); };
  fillLayer(&tsdf, truth, Vector3f::Constant(-2.4f), Vector3f::Constant(2.4f));
  EsdfLayer esdf(tsdf);
  EsdfIntegrator integrator(&tsdf, &esdf, testConfig());
  integrator.updateFromTsdf();
  // Outside, up to where the region's border is still farther than the sphere.
  const Errors outside = compareWithTruth(esdf, truth, 2.0f * kH, 1.0f,
                                          [&](const Vector3f& c) { return truth(c) > 0; });
  EXPECT_GT(outside.count, 20000u);
  EXPECT_EQ(outside.wrong_sign, 0u);
  EXPECT_LE(outside.max_over, 0.25f * kH);
  EXPECT_LE(outside.max_under, 1e-5f);
  // Inside (negative), down to the centre.
  const Errors inside = compareWithTruth(esdf, truth, 2.0f * kH, 1.0f,
                                         [&](const Vector3f& c) { return truth(c) < 0; });
  EXPECT_GT(inside.count, 2000u);
  EXPECT_EQ(inside.wrong_sign, 0u);
  EXPECT_LE(inside.max_over, 0.25f * kH);
  EXPECT_LE(inside.max_under, 1e-5f);
  const Errors near = compareWithTruth(esdf, truth, 1.5f * kH, 2.0f * kH);
  EXPECT_LE(near.max_over, 0.5f * kH);

  // Trilinear queries and gradients between the voxels.
  float max_error = 0.0f, max_angle = 0.0f;
  for (int i = 0; i < 200; ++i) {
    const float a = 0.37f * i, b = 0.11f * i;
    const Vector3f dir(std::cos(a) * std::cos(b), std::sin(a) * std::cos(b), std::sin(b));
    const Vector3f p = sphere.centre + dir * (1.25f + 0.004f * (i % 100));
    float d = 0.0f;
    ASSERT_TRUE(esdf.distanceAt(p, &d));
    max_error = std::max(max_error, std::abs(d - sphere.sdf(p)));
    Vector3f g;
    ASSERT_TRUE(esdf.gradientAt(p, &g));
    max_angle = std::max(max_angle, std::acos(std::clamp(g.normalized().dot(dir), -1.0f, 1.0f)));
    EXPECT_NEAR(g.norm(), 1.0f, 0.15f);
  }
  EXPECT_LE(max_error, 0.3f * kH);
  EXPECT_LE(max_angle, 0.1f);  // rad
}

TEST(Esdf, BoxDistancesAreEuclideanAroundEdgesAndCorners) {
  const Box box{Vector3f(0.013f, -0.027f, 0.041f), Vector3f(0.62f, 0.41f, 0.33f)};
  TsdfLayer tsdf(kH, 8);
  const Sdf truth = [&](const Vector3f& p) { return box.sdf(p); };
  fillLayer(&tsdf, truth, Vector3f::Constant(-2.0f), Vector3f::Constant(2.0f));
  EsdfLayer esdf(tsdf);
  EsdfIntegrator integrator(&tsdf, &esdf, testConfig());
  integrator.updateFromTsdf();
  // Around convex edges and corners the closest sites lie off the line to the
  // closest surface point: up to 0.6 voxels over.
  const Errors outside = compareWithTruth(esdf, truth, 2.0f * kH, 1.0f,
                                          [&](const Vector3f& c) { return truth(c) > 0; });
  EXPECT_GT(outside.count, 10000u);
  EXPECT_EQ(outside.wrong_sign, 0u);
  EXPECT_LE(outside.max_over, 0.6f * kH);
  EXPECT_LE(outside.max_under, 1e-5f);
  // Off the edges (closest point on a face) as on a plane.
  const Errors faces = compareWithTruth(esdf, truth, 2.0f * kH, 1.0f, [&](const Vector3f& c) {
    const Vector3f q = (c - box.centre).cwiseAbs() - box.half;
    return truth(c) > 0 && (q.array() > 0.0f).count() == 1;
  });
  EXPECT_GT(faces.count, 3000u);
  EXPECT_LE(faces.max_over, 0.25f * kH);
  EXPECT_LE(outside.max_under, 1e-5f);
  const Errors inside = compareWithTruth(esdf, truth, 2.0f * kH, 1.0f,
                                         [&](const Vector3f& c) { return truth(c) < 0; });
  EXPECT_GT(inside.count, 50u);
  EXPECT_EQ(inside.wrong_sign, 0u);
  EXPECT_LE(inside.max_over, 0.25f * kH);
  EXPECT_LE(inside.max_under, 1e-5f);
}

TEST(Esdf, HorizontalPlaneQueriesAreExact) {
  const Plane plane{Vector3f::UnitZ(), 0.033f};
  TsdfLayer tsdf(kH, 8);
  fillLayer(
      &tsdf, [&](const Vector3f& p) { return plane.sdf(p); }, Vector3f(-1.0f, -1.0f, -0.5f),
      Vector3f(1.0f, 1.0f, 1.2f));
  EsdfLayer esdf(tsdf);
  EsdfIntegrator integrator(&tsdf, &esdf, testConfig());
  integrator.updateFromTsdf();
  for (int i = 0; i < 50; ++i) {
    const Vector3f p(-0.7f + 0.027f * i, 0.5f - 0.019f * i, 0.25f + 0.015f * i);
    float d = 0.0f;
    ASSERT_TRUE(esdf.distanceAt(p, &d));
    EXPECT_NEAR(d, plane.sdf(p), 1e-5f);
    Vector3f g;
    ASSERT_TRUE(esdf.gradientAt(p, &g));
    EXPECT_TRUE(g.isApprox(Vector3f::UnitZ(), 1e-4f)) << g.transpose();
  }
  // Below the surface (negative, inside the band and beyond it).
  float d = 0.0f;
  ASSERT_TRUE(esdf.distanceAt(Vector3f(0.1f, 0.1f, -0.3f), &d));
  EXPECT_NEAR(d, -0.333f, 1e-5f);

  // A slice through z = 0.51: the voxels of the layer z in [0.5, 0.6) of the region,
  // at their centres, with the distance as intensity.
  const common::PointCloud slice = esdf.slice(2, 0.51f);
  EXPECT_EQ(slice.size(), 20u * 20u);
  ASSERT_EQ(slice.intensity.size(), slice.size());
  for (size_t i = 0; i < slice.size(); ++i) {
    EXPECT_FLOAT_EQ(slice.points[i].z(), 0.55f);
    EXPECT_NEAR(slice.intensity[i], 0.55f - 0.033f, 1e-5f);
    EXPECT_LE(slice.points[i].cwiseAbs().head<2>().maxCoeff(), 1.0f);
  }
  // Along x through the band: 20 x 18 known voxels with the TSDF's values in it.
  const common::PointCloud side = esdf.slice(0, -0.05f);
  EXPECT_EQ(side.size(), 20u * 17u);
  for (size_t i = 0; i < side.size(); ++i) {
    EXPECT_FLOAT_EQ(side.points[i].x(), -0.05f);
    EXPECT_NEAR(side.intensity[i], side.points[i].z() - 0.033f, 1e-5f);
  }
  EXPECT_TRUE(esdf.slice(1, 50.0f).empty());
  EXPECT_THROW(esdf.slice(3, 0.0f), std::invalid_argument);
  EXPECT_THROW(esdf.slice(0, std::numeric_limits<float>::quiet_NaN()), std::invalid_argument);
}

TEST(Esdf, UnknownSpaceStaysUnknown) {
  const Plane plane{Vector3f::UnitZ(), 0.033f};
  TsdfLayer tsdf(kH, 8);
  // Known only for x < 0; the blocks reach past it, and one block is never touched.
  fillLayer(
      &tsdf, [&](const Vector3f& p) { return plane.sdf(p); }, Vector3f(-1.0f, -1.0f, -0.5f),
      Vector3f(-0.2f, 1.0f, 1.2f));
  EsdfLayer esdf(tsdf);
  EsdfIntegrator integrator(&tsdf, &esdf, testConfig());
  integrator.updateFromTsdf();
  const EsdfVoxel* unknown = esdf.voxel(esdf.globalIndexOf(Vector3f(-0.15f, 0.0f, 0.5f)));
  ASSERT_NE(unknown, nullptr);  // allocated with the TSDF block
  EXPECT_FALSE(unknown->observed);
  float d = 1234.0f;
  EXPECT_FALSE(esdf.distanceAt(Vector3f(-0.15f, 0.0f, 0.5f), &d));
  EXPECT_FALSE(esdf.distanceAt(Vector3f(5.0f, 0.0f, 0.5f), &d));  // no block
  EXPECT_FALSE(esdf.distanceAt(Vector3f(0.0f, 0.0f, std::nanf("")), &d));
  EXPECT_EQ(d, 1234.0f);
  Vector3f g;
  EXPECT_FALSE(esdf.gradientAt(Vector3f(-0.2f, 0.0f, 0.5f), &g));  // straddles the border
  // At the border of the known region the voxel's own value is returned.
  EXPECT_TRUE(esdf.distanceAt(Vector3f(-0.22f, 0.0f, 0.55f), &d));
  EXPECT_NEAR(d, 0.55f - 0.033f, 1e-5f);

  // Clearing the TSDF in a region (weight 0) makes the ESDF there unknown again.
  for (const Index3& b : tsdf.blockIndices()) {
    Block* block = tsdf.block(b);
    const int n = block->voxelsPerSide();
    for (int i = 0; i < n * n * n; ++i) {
      const Vector3f c = tsdf.voxelCentre(b * n + Index3(i % n, (i / n) % n, i / (n * n)));
      if (c.x() < -0.6f && c.y() < -0.6f) {
        block->voxels()[i].weight = 0.0f;
        block->markUpdated();
      }
    }
  }
  integrator.updateFromTsdf();
  EXPECT_FALSE(esdf.distanceAt(Vector3f(-0.8f, -0.8f, 0.5f), &d));
  EXPECT_FALSE(esdf.distanceAt(Vector3f(-0.8f, -0.8f, 0.0f), &d));
  ASSERT_TRUE(esdf.distanceAt(Vector3f(-0.45f, -0.45f, 0.55f), &d));
  EXPECT_NEAR(d, 0.55f - 0.033f, 1e-5f);
  expectSame(difference(esdf, fullEsdf(tsdf, testConfig())));

  // TSDF blocks that are gone take their ESDF blocks with them.
  tsdf.clear();
  integrator.updateFromTsdf();
  EXPECT_EQ(esdf.blockCount(), 0u);
}

TEST(Esdf, RemovedObjectRaisesTheDistancesAndAddedOneLowersThem) {
  // A box standing on the floor z = 0; the TSDF observes 0.5 m below to 1.4 m above.
  const Box box{Vector3f(0.05f, 0.02f, 0.25f), Vector3f(0.3f, 0.25f, 0.25f)};
  const Plane floor{Vector3f::UnitZ(), 0.0f};
  const Sdf with_box = [&](const Vector3f& p) { return std::min(floor.sdf(p), box.sdf(p)); };
  const Sdf without_box = [&](const Vector3f& p) { return floor.sdf(p); };
  const Vector3f lo(-1.6f, -1.6f, -0.5f), hi(1.6f, 1.6f, 1.4f);
  TsdfLayer tsdf(kH, 8);
  fillLayer(&tsdf, with_box, lo, hi);
  EsdfLayer esdf(tsdf);
  const EsdfConfig config = testConfig();
  EsdfIntegrator integrator(&tsdf, &esdf, config);
  integrator.updateFromTsdf();
  EXPECT_TRUE(tsdf.updatedBlocks(kEsdf).empty());
  EXPECT_EQ(tsdf.updatedBlocks(kMesh).size(), tsdf.blockCount());  // left for the mesher
  const Vector3f above(0.05f, 0.02f, 0.85f);                       // 0.35 m above the box top
  float d = 0.0f;
  ASSERT_TRUE(esdf.distanceAt(above, &d));
  EXPECT_NEAR(d, 0.35f, 0.25f * kH);
  const auto inner = [](const Vector3f& c) { return c.head<2>().cwiseAbs().maxCoeff() < 1.0f; };

  // The box is taken away: the space where it stood is seen free.
  fillLayer(&tsdf, without_box, Vector3f(-0.4f, -0.4f, -0.5f), Vector3f(0.5f, 0.5f, 0.7f));
  const EsdfUpdateStats stats = integrator.updateFromTsdf();
  EXPECT_GT(stats.raised_voxels, 0u);
  ASSERT_TRUE(esdf.distanceAt(above, &d));
  EXPECT_NEAR(d, 0.85f, 0.25f * kH);
  const Errors raised = compareWithTruth(esdf, without_box, 2.0f * kH, 1.2f, inner);
  EXPECT_GT(raised.count, 4000u);
  EXPECT_EQ(raised.wrong_sign, 0u);
  EXPECT_LE(raised.max_over, 0.25f * kH);
  EXPECT_LE(raised.max_under, 1e-5f);
  EXPECT_EQ(invalidParents(esdf), 0u);
  LayerDifference diff = difference(esdf, fullEsdf(tsdf, config));
  EXPECT_EQ(diff.voxels, tsdf.blockCount() * 512u);
  expectSame(diff);

  // And put back: the distances fall again.
  fillLayer(&tsdf, with_box, Vector3f(-0.4f, -0.4f, -0.5f), Vector3f(0.5f, 0.5f, 0.7f));
  integrator.updateFromTsdf();
  ASSERT_TRUE(esdf.distanceAt(above, &d));
  EXPECT_NEAR(d, 0.35f, 0.25f * kH);
  const Errors lowered = compareWithTruth(esdf, with_box, 2.0f * kH, 1.2f, inner);
  EXPECT_LE(lowered.max_over, 0.6f * kH);  // the box's edges
  EXPECT_LE(lowered.max_under, 1e-5f);
  expectSame(difference(esdf, fullEsdf(tsdf, config)));
}

namespace {

// Sets the voxels whose centre lies in [lo, hi] (allocated blocks only) to `sdf`
// truncated at 3 voxels, or unknown (weight 0) when sdf is null.
void setRegion(TsdfLayer* layer, const Sdf& sdf, const Vector3f& lo, const Vector3f& hi) {
  const float trunc = 3.0f * layer->voxelSize();
  const int n = layer->voxelsPerSide();
  for (const Index3& b : layer->blockIndices()) {
    Block* block = layer->block(b);
    for (int i = 0; i < n * n * n; ++i) {
      const Vector3f c = layer->voxelCentre(b * n + Index3(i % n, (i / n) % n, i / (n * n)));
      if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
      TsdfVoxel& v = block->voxels()[i];
      v.weight = sdf ? 1.0f : 0.0f;
      v.distance = sdf ? std::clamp(sdf(c), -trunc, trunc) : 0.0f;
      block->markUpdated();
    }
  }
}

}  // namespace

TEST(Esdf, IncrementalUpdatesEqualAFullRecomputationWhenPathsAreCutOrSurfacesMove) {
  // A floor z = 0 seen from 0.3 m below to 1.4 m above; then the known space
  // between the floor and the voxels above is cut, reopened, a ball appears in
  // the air and goes again, and a corner of the region is forgotten.
  const Plane floor{Vector3f::UnitZ(), 0.0f};
  const Sphere ball{Vector3f(0.32f, -0.21f, 0.9f), 0.27f};
  const Sdf plain = [&](const Vector3f& p) { return floor.sdf(p); };
  const Sdf with_ball = [&](const Vector3f& p) { return std::min(floor.sdf(p), ball.sdf(p)); };
  const Vector3f lo(-1.2f, -1.2f, -0.3f), hi(1.2f, 1.2f, 1.4f);
  TsdfLayer tsdf(kH, 8);
  fillLayer(&tsdf, plain, lo, hi);
  EsdfLayer esdf(tsdf);
  EsdfConfig config = testConfig();
  config.site_tolerance_voxels = 0.0f;
  EsdfIntegrator integrator(&tsdf, &esdf, config);
  integrator.updateFromTsdf();
  const Vector3f above(-0.61f, 0.13f, 1.05f);
  float d = 0.0f;
  ASSERT_TRUE(esdf.distanceAt(above, &d));
  EXPECT_NEAR(d, 1.05f, 0.25f * kH);

  const auto expectFull = [&](const char* step) {
    SCOPED_TRACE(step);
    const LayerDifference diff = difference(esdf, fullEsdf(tsdf, config));
    EXPECT_EQ(diff.voxels, tsdf.blockCount() * 512u);
    expectSame(diff);
    EXPECT_EQ(invalidParents(esdf), 0u);
  };
  // A slab of unknown voxels between the floor and the voxels above it: their
  // sites are still there, but not the known voxels that led to them.
  setRegion(&tsdf, nullptr, Vector3f(-1.3f, -1.3f, 0.45f), Vector3f(0.3f, 1.3f, 0.65f));
  integrator.updateFromTsdf();
  expectFull("cut");
  ASSERT_TRUE(esdf.distanceAt(above, &d));
  EXPECT_GT(d, 1.2f);  // the floor below is out of reach
  setRegion(&tsdf, plain, Vector3f(-1.3f, -1.3f, 0.45f), Vector3f(0.3f, 1.3f, 0.65f));
  integrator.updateFromTsdf();
  expectFull("reopened");
  ASSERT_TRUE(esdf.distanceAt(above, &d));
  EXPECT_NEAR(d, 1.05f, 0.25f * kH);
  // The ball: a negative region and a band appear in the free space.
  setRegion(&tsdf, with_ball, Vector3f(-0.2f, -0.7f, 0.4f), Vector3f(0.8f, 0.3f, 1.3f));
  integrator.updateFromTsdf();
  expectFull("ball");
  const Index3 centre = esdf.globalIndexOf(ball.centre);
  ASSERT_TRUE(esdf.voxel(centre)->observed);
  EXPECT_FALSE(esdf.voxel(centre)->fixed);
  EXPECT_NEAR(esdf.voxel(centre)->distance, ball.sdf(esdf.voxelCentre(centre)), 0.25f * kH);
  EXPECT_LT(esdf.voxel(centre)->distance, -1.5f * kH);
  setRegion(&tsdf, plain, Vector3f(-0.2f, -0.7f, 0.4f), Vector3f(0.8f, 0.3f, 1.3f));
  integrator.updateFromTsdf();
  expectFull("ball gone");
  ASSERT_TRUE(esdf.distanceAt(ball.centre, &d));
  EXPECT_NEAR(d, 0.9f, 0.25f * kH);
  // Every voxel of a corner of blocks loses its observed state.
  setRegion(&tsdf, nullptr, Vector3f(-1.3f, -1.3f, -0.4f), Vector3f(-0.4f, -0.4f, 1.5f));
  integrator.updateFromTsdf();
  expectFull("forgotten");
  EXPECT_FALSE(esdf.distanceAt(Vector3f(-0.8f, -0.8f, 0.5f), &d));
}

TEST(Esdf, RandomIncrementalChangesEqualAFullRecomputation) {
  // Random balls and slabs written into, and cleared from, random boxes of a
  // small layer; after each update the ESDF must be the full recomputation's.
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  const auto uniform = [&](float a, float b) { return a + (b - a) * u01(rng); };
  TsdfLayer tsdf(kH, 8);
  const Vector3f lo(-0.8f, -0.8f, -0.8f), hi(0.8f, 0.8f, 0.8f);
  const Plane floor{Vector3f(0.1f, -0.2f, 1.0f).normalized(), -0.3f};
  fillLayer(
      &tsdf, [&](const Vector3f& p) { return floor.sdf(p); }, lo, hi);
  EsdfLayer esdf(tsdf);
  EsdfConfig config = testConfig(0.9f);
  config.site_tolerance_voxels = 0.0f;
  EsdfIntegrator integrator(&tsdf, &esdf, config);
  integrator.updateFromTsdf();
  size_t raised = 0;
  for (int round = 0; round < 30; ++round) {
    SCOPED_TRACE(round);
    for (int change = 0; change < 3; ++change) {
      const Vector3f centre(uniform(-0.8f, 0.8f), uniform(-0.8f, 0.8f), uniform(-0.8f, 0.8f));
      const Vector3f half(uniform(0.05f, 0.5f), uniform(0.05f, 0.5f), uniform(0.05f, 0.5f));
      const float kind = u01(rng);
      const Sphere s{centre + Vector3f(uniform(-0.2f, 0.2f), 0.0f, 0.0f), uniform(0.1f, 0.4f)};
      const Plane p{Vector3f(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)).normalized(),
                    uniform(-0.5f, 0.5f)};
      Sdf sdf;
      if (kind < 0.3f) {
        sdf = [=](const Vector3f& q) { return std::min(floor.sdf(q), s.sdf(q)); };
      } else if (kind < 0.6f) {
        sdf = [=](const Vector3f& q) { return p.sdf(q); };
      } else if (kind < 0.8f) {
        sdf = [=](const Vector3f& q) { return floor.sdf(q); };
      }  // else unknown
      setRegion(&tsdf, sdf, centre - half, centre + half);
    }
    raised += integrator.updateFromTsdf().raised_voxels;
    const LayerDifference diff = difference(esdf, fullEsdf(tsdf, config));
    expectSame(diff);
    EXPECT_EQ(invalidParents(esdf), 0u);
  }
  EXPECT_GT(raised, 0u);
}

TEST(Esdf, IncrementalUpdatesAfterIntegrationEqualAFullRecomputation) {
  // A sphere scanned with carving from three sides, the ESDF updated after each.
  const Sphere sphere{Vector3f(0.3f, 0.1f, 0.2f), 1.0f};
  TsdfLayer tsdf(kH, 8);
  IntegratorConfig ic;
  ic.height_threshold = -std::numeric_limits<float>::infinity();
  ic.carve_free_space = true;
  TsdfIntegrator tsdf_integrator(&tsdf, ic);
  EsdfLayer esdf(tsdf);
  EsdfConfig config = testConfig(1.0f);
  config.site_tolerance_voxels = 0.0f;  // follow every change of the band
  EsdfIntegrator integrator(&tsdf, &esdf, config);
  const std::vector<Vector3f> origins = {
      {3.5f, 0.3f, 0.8f}, {-0.5f, 3.4f, -0.6f}, {0.2f, -2.9f, 1.9f}};
  size_t raised = 0;
  for (const Vector3f& origin : origins) {
    const Vector3f x = (sphere.centre - origin).normalized();
    const Vector3f y = Vector3f::UnitZ().cross(x).normalized();
    Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
    pose.linear() << x, y, x.cross(y);
    pose.translation() = origin;
    std::vector<Vector3f> points;
    for (float a = -0.45f; a <= 0.45f; a += 0.006f) {
      for (float b = -0.45f; b <= 0.45f; b += 0.006f) {
        const Vector3f d = Vector3f(1.0f, std::tan(a), std::tan(b)).normalized();
        const std::optional<float> t = sphere.hit(origin, pose.linear() * d);
        if (t) points.push_back(d * *t);
      }
    }
    tsdf_integrator.integrate(pose, points);
    const EsdfUpdateStats stats = integrator.updateFromTsdf();
    EXPECT_GT(stats.tsdf_blocks, 0u);
    raised += stats.raised_voxels;
    const EsdfLayer full = fullEsdf(tsdf, config);
    const LayerDifference diff = difference(esdf, full);
    EXPECT_EQ(diff.voxels, tsdf.blockCount() * 512u);
    expectSame(diff);
    EXPECT_EQ(invalidParents(esdf), 0u);
    EXPECT_EQ(invalidParents(full), 0u);
  }
  EXPECT_GT(raised, 0u);  // re-weighted band voxels moved some sites
  // The fused field is Euclidean where it is known and the sphere seen from all sides.
  const Errors e = compareWithTruth(
      esdf, [&](const Vector3f& p) { return sphere.sdf(p); }, 3.0f * kH, 0.9f,
      [&](const Vector3f& c) { return sphere.sdf(c) > 0 && (c - sphere.centre).x() > 0.3f; });
  EXPECT_GT(e.count, 500u);
  EXPECT_EQ(e.wrong_sign, 0u);
  EXPECT_LE(e.max_over, 0.5f * kH);
  EXPECT_LE(e.max_under, 0.5f * kH);
}

TEST(Esdf, ClearThenUpdateRecomputesEverything) {
  const Sphere sphere{Vector3f::Zero(), 0.8f};
  TsdfLayer tsdf(kH, 8);
  fillLayer(
      &tsdf, [&](const Vector3f& p) { return sphere.sdf(p); }, Vector3f::Constant(-1.5f),
      Vector3f::Constant(1.5f));
  EsdfLayer esdf(tsdf);
  EsdfIntegrator integrator(&tsdf, &esdf, testConfig());
  integrator.updateFromTsdf();
  const EsdfLayer reference = fullEsdf(tsdf, testConfig());
  integrator.clear();
  EXPECT_EQ(esdf.blockCount(), 0u);
  EXPECT_TRUE(tsdf.updatedBlocks(kEsdf).empty());
  const EsdfUpdateStats stats = integrator.updateFromTsdf();  // no flags, yet a full update
  EXPECT_EQ(stats.tsdf_blocks, tsdf.blockCount());
  const LayerDifference diff = difference(esdf, reference);
  EXPECT_EQ(diff.state_mismatch, 0u);
  EXPECT_EQ(diff.max_distance_difference, 0.0f);
  EXPECT_GT(esdf.memoryBytes(), esdf.blockCount() * 512u * sizeof(EsdfVoxel) - 1u);
  // Nothing flagged: nothing to do.
  EXPECT_EQ(integrator.updateFromTsdf().tsdf_blocks, 0u);
}

TEST(Esdf, BadConfigurationsAndLayersAreRejected) {
  TsdfLayer tsdf(kH, 8);
  EsdfLayer esdf(tsdf);
  EsdfLayer other(0.2f, 8);
  EXPECT_THROW(EsdfIntegrator(nullptr, &esdf), std::invalid_argument);
  EXPECT_THROW(EsdfIntegrator(&tsdf, nullptr), std::invalid_argument);
  EXPECT_THROW(EsdfIntegrator(&tsdf, &other), std::invalid_argument);
  EsdfConfig c;
  c.max_distance = 0.0f;
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  c = EsdfConfig();
  c.max_distance = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  c = EsdfConfig();
  c.fixed_band_voxels = -1.0f;
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  c = EsdfConfig();
  c.min_weight = -1.0f;
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  c = EsdfConfig();
  c.site_tolerance_voxels = -0.1f;
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  c = EsdfConfig();
  c.full_update_fraction = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  c.full_update_fraction = -1.0f;
  EXPECT_THROW(EsdfIntegrator(&tsdf, &esdf, c), std::invalid_argument);
  EXPECT_THROW(EsdfLayer(0.0f), std::invalid_argument);
  EXPECT_THROW(EsdfLayer(0.1f, 1), std::invalid_argument);
}

TEST(Esdf, BandChangesWithinTheToleranceAreKept) {
  const Plane plane{Vector3f::UnitZ(), 0.033f};
  TsdfLayer tsdf(kH, 8);
  fillLayer(
      &tsdf, [&](const Vector3f& p) { return plane.sdf(p); }, Vector3f(-1.0f, -1.0f, -0.5f),
      Vector3f(1.0f, 1.0f, 1.2f));
  EsdfLayer esdf(tsdf);
  EsdfConfig config = testConfig();
  config.site_tolerance_voxels = 0.1f;  // 1 cm
  EsdfIntegrator integrator(&tsdf, &esdf, config);
  integrator.updateFromTsdf();
  const auto shift = [&](float dz) {
    for (const Index3& b : tsdf.blockIndices()) {
      for (TsdfVoxel& v : tsdf.block(b)->voxels()) {
        if (v.weight > 0.0f) v.distance -= dz;
      }
      tsdf.block(b)->markUpdated();
    }
  };
  const Vector3f p(0.1f, 0.2f, 0.6f);
  float before = 0.0f, after = 0.0f;
  ASSERT_TRUE(esdf.distanceAt(p, &before));
  shift(0.008f);  // the plane rises by 8 mm: kept
  EsdfUpdateStats stats = integrator.updateFromTsdf();
  EXPECT_EQ(stats.changed_voxels, 0u);
  EXPECT_EQ(stats.raised_voxels, 0u);
  ASSERT_TRUE(esdf.distanceAt(p, &after));
  EXPECT_EQ(after, before);
  // The field is the full recomputation's from the band values it kept.
  TsdfLayer kept(kH, 8);
  for (const Index3& b : tsdf.blockIndices()) {
    kept.allocateBlock(b).voxels() = tsdf.block(b)->voxels();
    for (size_t i = 0; i < kept.block(b)->voxels().size(); ++i) {
      const EsdfVoxel& v = esdf.block(b)->voxels()[i];
      if (v.fixed) kept.block(b)->voxels()[i].distance = v.distance;
    }
  }
  expectSame(difference(esdf, fullEsdf(kept, config)));
  EXPECT_GT(difference(esdf, fullEsdf(tsdf, config)).distance_mismatch, 0u);
  shift(0.008f);  // 16 mm in all: followed
  stats = integrator.updateFromTsdf();
  EXPECT_GT(stats.changed_voxels, 0u);
  EXPECT_GT(stats.raised_voxels, 0u);
  ASSERT_TRUE(esdf.distanceAt(p, &after));
  EXPECT_NEAR(after, before - 0.016f, 1e-5f);
  expectSame(difference(esdf, fullEsdf(tsdf, config)));
}

TEST(Esdf, UpdatesOfMostBlocksRecomputeEverything) {
  const Sphere sphere{Vector3f(0.05f, -0.02f, 0.01f), 0.7f};
  TsdfLayer tsdf(kH, 8);
  const Sdf truth = [&](const Vector3f& p) { return sphere.sdf(p); };
  fillLayer(&tsdf, truth, Vector3f::Constant(-1.2f), Vector3f::Constant(1.2f));
  EsdfLayer esdf(tsdf);
  EsdfConfig config = testConfig();
  config.full_update_fraction = 0.5f;
  EsdfIntegrator integrator(&tsdf, &esdf, config);
  integrator.updateFromTsdf();
  // A few blocks change: incremental.
  const Sphere moved{Vector3f(0.12f, -0.02f, 0.01f), 0.7f};
  setRegion(
      &tsdf, [&](const Vector3f& p) { return moved.sdf(p); }, Vector3f(0.5f, -0.3f, -0.3f),
      Vector3f(0.9f, 0.3f, 0.3f));
  const size_t flagged = tsdf.updatedBlocks(kEsdf).size();
  ASSERT_LT(flagged, tsdf.blockCount() / 2);
  EXPECT_EQ(integrator.updateFromTsdf().tsdf_blocks, flagged);
  expectSame(difference(esdf, fullEsdf(tsdf, config)));
  // Most of them change: a full recomputation, the same field.
  setRegion(
      &tsdf, [&](const Vector3f& p) { return moved.sdf(p); }, Vector3f::Constant(-1.3f),
      Vector3f(1.3f, 1.3f, 0.5f));
  ASSERT_GT(tsdf.updatedBlocks(kEsdf).size(), tsdf.blockCount() / 2);
  EXPECT_EQ(integrator.updateFromTsdf().tsdf_blocks, tsdf.blockCount());
  EXPECT_TRUE(tsdf.updatedBlocks(kEsdf).empty());
  expectSame(difference(esdf, fullEsdf(tsdf, config)));
}

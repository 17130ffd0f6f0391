#include "hull_modelling/tsdf/integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <unordered_map>

#include "hull_modelling/tsdf/deskew.h"

namespace hull_modelling {
namespace tsdf {

namespace {

// a mod b in [0, b) for b > 0.
int floorMod(int a, int b) {
  const int m = a % b;
  return m < 0 ? m + b : m;
}

uint8_t blendChannel(float old_weight, uint8_t old_value, float weight, uint8_t value,
                     float total) {
  const float v = (old_weight * old_value + weight * value) / total;
  return static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, v + 0.5f)));
}

// The longest band along a ray, in band lengths along the normal.
constexpr float kMaxStretch = 4.0f;

// The rays of a footprint other than its central one start this many voxels in
// front of the surface: enough for the crossing, not the whole truncation.
constexpr float kFootprintFrontVoxels = 1.5f;

// A return with a neighbour on one side only along a grid direction (the edge of
// what it saw, as the top of a pipe against what lies behind it, or a corner)
// whose grid step that way is at least kOpenSideMinStepVoxels (far away) also
// stands for the free space up to kOpenSideVoxels past itself on that side.
// Rays to there stop at its tangent plane, with no band behind it: the voxels
// just past the edge are observed in front of the surface, so the cubes at the
// edge close, and no surface is placed where nothing was seen. Without them no
// ray of a sweep reaches those voxels (the next return that way is far behind,
// or none), and the edge of a far surface is not meshed.
constexpr float kOpenSideVoxels = 0.5f;
constexpr float kOpenSideMinStepVoxels = 3.5f;

// The per-thread part of the integration: walks every ray and applies the
// updates of the blocks this thread owns.
class RayCaster {
 public:
  struct Params {
    float voxel_size;
    int voxels_per_side;
    float truncation;
    bool drop_off;
    bool carve;
    float max_weight;
  };

  RayCaster(TsdfLayer* layer, std::mutex* layer_mutex, const Params& params, int thread,
            int threads)
      : layer_(layer), layer_mutex_(layer_mutex), p_(params), thread_(thread), threads_(threads) {}

  size_t updates() const { return updates_; }

  // `normal`: unit, towards the sensor, or zero for the projective distance.
  // `front`: the band starts this far in front of the surface (at most the
  // truncation), m; carving still starts at the origin. `behind`: it ends this
  // far behind it (at most the truncation), m.
  void cast(const Eigen::Vector3f& origin, const Eigen::Vector3f& point, float range,
            const Eigen::Vector3f& normal, float ray_weight, const float* intensity,
            const common::Rgb* color, float front, float behind) {
    const float inv_voxel = 1.0f / p_.voxel_size;
    const bool planar = normal.x() != 0.0f || normal.y() != 0.0f || normal.z() != 0.0f;
    const Eigen::Vector3f dir = (point - origin) / range;
    // With a normal the band is along the normal: 1 / cos(incidence) times longer
    // along the ray, at most kMaxStretch.
    float stretch = 1.0f;
    if (planar) stretch = 1.0f / std::max(-normal.dot(dir), 1.0f / kMaxStretch);
    // The drop-off starts one voxel behind the surface (half the band behind at most).
    const float drop_off_epsilon = std::min(p_.voxel_size, 0.5f * behind);
    const float start_dist = p_.carve ? 0.0f : std::max(0.0f, range - stretch * front);
    const float end_dist = range + stretch * behind;
    // The segment in voxel units.
    const Eigen::Vector3f a = (origin + dir * start_dist) * inv_voxel;
    const Eigen::Vector3f b = (origin + dir * end_dist) * inv_voxel;
    const Index3 ia(static_cast<int>(std::floor(a.x())), static_cast<int>(std::floor(a.y())),
                    static_cast<int>(std::floor(a.z())));
    const Index3 ib(static_cast<int>(std::floor(b.x())), static_cast<int>(std::floor(b.y())),
                    static_cast<int>(std::floor(b.z())));
    Index3 block = blockOf(ia);
    // A segment whose ends lie in one (convex) block stays in it.
    if (threads_ > 1 && owner(block) != thread_ && block == blockOf(ib)) return;

    const Eigen::Vector3f d = b - a;
    int step[3];
    float t_max[3];
    float t_delta[3];
    for (int k = 0; k < 3; ++k) {
      if (d[k] > 0.0f) {
        step[k] = 1;
        t_delta[k] = 1.0f / d[k];
        t_max[k] = (static_cast<float>(ia[k]) + 1.0f - a[k]) * t_delta[k];
      } else if (d[k] < 0.0f) {
        step[k] = -1;
        t_delta[k] = -1.0f / d[k];
        t_max[k] = (a[k] - static_cast<float>(ia[k])) * t_delta[k];
      } else {
        step[k] = 0;
        t_delta[k] = std::numeric_limits<float>::infinity();
        t_max[k] = std::numeric_limits<float>::infinity();
      }
    }
    // Exactly one step per voxel border crossed between the two ends.
    const int steps = (ib - ia).cwiseAbs().sum();

    const int n = p_.voxels_per_side;
    Index3 global = ia;
    Index3 local = ia - block * n;
    bool owned = owner(block) == thread_;
    Block* blk = nullptr;
    const float origin_proj = origin.dot(dir);
    const float point_proj = normal.dot(point);
    for (int i = 0;; ++i) {
      if (owned) {
        const Eigen::Vector3f centre =
            (global.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * p_.voxel_size;
        const float sdf =
            planar ? normal.dot(centre) - point_proj : range - (centre.dot(dir) - origin_proj);
        if (sdf >= -behind) {
          float w = ray_weight;
          if (p_.drop_off && sdf < -drop_off_epsilon) {
            w *= (behind + sdf) / (behind - drop_off_epsilon);
          }
          if (w > 0.0f) {
            if (blk == nullptr) blk = blockFor(block);
            update(&blk->voxel(local), std::min(sdf, p_.truncation), w, intensity, color);
            blk->markUpdated();
          }
        }
      }
      if (i == steps) break;
      int axis = t_max[0] < t_max[1] ? 0 : 1;
      if (t_max[2] < t_max[axis]) axis = 2;
      global[axis] += step[axis];
      local[axis] += step[axis];
      t_max[axis] += t_delta[axis];
      if (local[axis] == n || local[axis] < 0) {
        local[axis] -= step[axis] * n;
        block[axis] += step[axis];
        owned = owner(block) == thread_;
        blk = nullptr;
      }
    }
  }

 private:
  Index3 blockOf(const Index3& g) const { return layer_->blockIndexOfGlobal(g); }

  int owner(const Index3& block) const {
    return threads_ == 1 ? 0 : floorMod(block.x() + block.y() + block.z(), threads_);
  }

  Block* blockFor(const Index3& index) {
    const auto it = blocks_.find(index);
    if (it != blocks_.end()) return it->second;
    Block* blk;
    {
      std::lock_guard<std::mutex> lock(*layer_mutex_);
      blk = &layer_->allocateBlock(index);
    }
    blocks_.emplace(index, blk);
    return blk;
  }

  void update(TsdfVoxel* v, float tsdf, float w, const float* intensity, const common::Rgb* color) {
    const float old_weight = v->weight;
    const float total = old_weight + w;
    v->distance = (old_weight * v->distance + w * tsdf) / total;
    if (intensity != nullptr) {
      v->intensity = (old_weight * v->intensity + w * *intensity) / total;
    }
    if (color != nullptr) {
      v->r = blendChannel(old_weight, v->r, w, color->r, total);
      v->g = blendChannel(old_weight, v->g, w, color->g, total);
      v->b = blendChannel(old_weight, v->b, w, color->b, total);
    }
    v->weight = std::min(total, p_.max_weight);
    ++updates_;
  }

  TsdfLayer* layer_;
  std::mutex* layer_mutex_;
  Params p_;
  int thread_;
  int threads_;
  std::unordered_map<Index3, Block*, Index3Hash> blocks_;  ///< owned blocks met so far
  size_t updates_ = 0;
};

}  // namespace

TsdfIntegrator::TsdfIntegrator(TsdfLayer* layer, const IntegratorConfig& config)
    : layer_(layer), config_(config) {
  if (layer_ == nullptr) throw std::invalid_argument("TSDF integrator: no layer");
  if (!(config_.truncation_voxels > 0.0f) || !(config_.max_range > 0.0f) ||
      !(config_.robot_radius >= 0.0f) || !(config_.max_weight > 0.0f) ||
      !(config_.weight_min_range > 0.0f) || std::isnan(config_.height_threshold) ||
      !(config_.takeoff_radius >= 0.0f) || !(config_.footprint_max_voxels >= 0.0f) ||
      !(config_.normal_max_off_plane_voxels > 0.0f) || config_.threads < 1 ||
      !(config_.behind_truncation_voxels >= 0.0f) || !(config_.normal_max_range_jump > 0.0f) ||
      !(config_.normal_min_cos_incidence >= 0.0f) || !(config_.normal_min_cos_incidence < 1.0f)) {
    throw std::invalid_argument(
        "TSDF integrator: truncation_voxels, max_range, max_weight, weight_min_range, "
        "normal_max_range_jump and normal_max_off_plane_voxels must be positive, robot_radius, "
        "behind_truncation_voxels, takeoff_radius and footprint_max_voxels non-negative, "
        "normal_min_cos_incidence in [0, 1), height_threshold a number and threads >= 1");
  }
  truncation_ = config_.truncation_voxels * layer_->voxelSize();
  behind_ = config_.behind_truncation_voxels > 0.0f
                ? std::min(truncation_, config_.behind_truncation_voxels * layer_->voxelSize())
                : truncation_;
}

bool TsdfIntegrator::checkHeight(const Eigen::Vector3f& sensor_origin, size_t n,
                                 IntegrationStats* stats) {
  if (!has_first_origin_) {
    first_origin_ = sensor_origin.head<2>();
    has_first_origin_ = true;
  }
  if (!started_ && (sensor_origin.z() > config_.height_threshold ||
                    (config_.takeoff_radius > 0.0f &&
                     (sensor_origin.head<2>() - first_origin_).norm() > config_.takeoff_radius))) {
    started_ = true;
  }
  if (!started_) stats->skipped_below_height += n;
  return started_;
}

Eigen::Vector3f TsdfIntegrator::gridNormal(const common::PointCloud& sweep, size_t i, float range,
                                           Footprint* footprint, bool* off_plane) const {
  *off_plane = false;
  const size_t w = sweep.width, h = sweep.height;
  const size_t row = i / w, col = i % w;
  const float max_jump = config_.normal_max_range_jump * range;
  // A neighbour counts when it is valid and at about the same range (no depth edge).
  const auto usable = [&](size_t j) -> bool {
    return sweep.isValid(j) && std::abs(sweep.points[j].norm() - range) <= max_jump;
  };
  // The difference across point i along the grid, central when both sides count;
  // the footprint's extent (k: 0 row, 1 column) reaches halfway to each of them.
  Footprint f;
  const auto tangent = [&](bool has_minus, size_t minus, bool has_plus, size_t plus, int k,
                           Eigen::Vector3f* t) -> bool {
    const bool m = has_minus && usable(minus), q = has_plus && usable(plus);
    if (!m && !q) return false;
    *t = sweep.points[q ? plus : i] - sweep.points[m ? minus : i];
    f.lo[k] = m ? -0.5f : 0.0f;
    f.hi[k] = q ? 0.5f : 0.0f;
    return true;
  };
  Eigen::Vector3f along_row, along_column;
  if (!tangent(col > 0, i - 1, col + 1 < w, i + 1, 0, &along_row) ||
      !tangent(row > 0, i - w, row + 1 < h, i + w, 1, &along_column)) {
    return Eigen::Vector3f::Zero();
  }
  Eigen::Vector3f normal = along_row.cross(along_column);
  const float length = normal.norm();
  if (!(length > 0.0f) || !std::isfinite(length)) return Eigen::Vector3f::Zero();
  normal /= length;
  // Towards the sensor, at the sensor's origin in its own frame.
  const float cos_incidence = -normal.dot(sweep.points[i]) / range;
  if (cos_incidence < 0.0f) normal = -normal;
  if (std::abs(cos_incidence) < config_.normal_min_cos_incidence) return Eigen::Vector3f::Zero();
  f.a = along_row / (f.hi[0] - f.lo[0] > 0.75f ? 2.0f : 1.0f);
  f.b = along_column / (f.hi[1] - f.lo[1] > 0.75f ? 2.0f : 1.0f);
  // A neighbour off the tangent plane (an edge, a thin part, the next stair
  // tread) leaves the plane in doubt.
  const float off = config_.normal_max_off_plane_voxels * layer_->voxelSize();
  const size_t neighbours[4] = {i - 1, i + 1, i - w, i + w};
  for (int k = 0; k < 4; ++k) {
    const bool used = (k % 2 == 0 ? f.lo[k / 2] : f.hi[k / 2]) != 0.0f;
    if (used && std::abs(normal.dot(sweep.points[neighbours[k]] - sweep.points[i])) > off) {
      *off_plane = true;
      return Eigen::Vector3f::Zero();
    }
  }
  const float voxel = layer_->voxelSize();
  for (int k = 0; k < 2; ++k) {
    const float step = (k == 0 ? f.a : f.b).norm();
    const bool one_sided = (f.lo[k] == 0.0f) != (f.hi[k] == 0.0f);
    if (!one_sided || step < kOpenSideMinStepVoxels * voxel) continue;
    const float e = std::min(0.5f, kOpenSideVoxels * voxel / step);
    f.open[k] = f.lo[k] == 0.0f ? -e : e;
  }

  *footprint = f;
  return normal;
}

bool TsdfIntegrator::keepRange(float range, IntegrationStats* stats) const {
  // A ray needs a direction: a zero range counts as too close even with no radius.
  if (!(range > 0.0f) || range < config_.robot_radius) {
    ++stats->skipped_too_close;
    return false;
  }
  if (range > config_.max_range) {
    ++stats->skipped_too_far;
    return false;
  }
  return true;
}

void TsdfIntegrator::addRay(const Eigen::Vector3f& origin, const Eigen::Vector3f& point,
                            float range, size_t source, const Eigen::Vector3f& normal,
                            const Footprint& footprint, bool short_band) {
  const float r = std::max(range, config_.weight_min_range);
  const bool planar = normal.x() != 0.0f || normal.y() != 0.0f || normal.z() != 0.0f;
  rays_.push_back(Ray{origin, point, normal, footprint, range, 1.0f / (r * r),
                      planar || short_band ? behind_ : truncation_, source});
}

IntegrationStats TsdfIntegrator::integrate(const Eigen::Isometry3f& world_T_sensor,
                                           const std::vector<Eigen::Vector3f>& points_sensor,
                                           const std::vector<float>* intensity,
                                           const std::vector<common::Rgb>* colors) {
  const size_t n = points_sensor.size();
  if ((intensity != nullptr && intensity->size() != n) ||
      (colors != nullptr && colors->size() != n)) {
    throw std::invalid_argument("TSDF integrator: " + std::to_string(n) +
                                " points but intensity or colours of another size");
  }
  IntegrationStats stats;
  stats.points = n;
  const Eigen::Vector3f origin = world_T_sensor.translation();
  if (!origin.allFinite() || !world_T_sensor.linear().allFinite()) {
    throw std::invalid_argument("TSDF integrator: the sensor pose is not finite");
  }
  if (!checkHeight(origin, n, &stats)) return stats;
  rays_.clear();
  rays_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = points_sensor[i];
    if (!p.allFinite()) {
      ++stats.skipped_invalid;
      continue;
    }
    const float range = p.norm();
    if (!keepRange(range, &stats)) continue;
    addRay(origin, world_T_sensor * p, range, i);
  }
  castRays(intensity, colors, &stats);
  return stats;
}

IntegrationStats TsdfIntegrator::integrateSweep(const common::PointCloud& sweep,
                                                const PoseFunction& world_T_sensor_at) {
  sweep.validate();
  SweepPoses poses(sweep, world_T_sensor_at);
  IntegrationStats stats;
  const size_t n = sweep.size();
  stats.points = n;
  // Normals need the grid: an organized sweep of at least two rows.
  const bool grid = config_.normal_distance && sweep.height > 1 && sweep.width > 1 &&
                    static_cast<size_t>(sweep.width) * sweep.height == n;
  const Eigen::Isometry3d& at_stamp = poses.atStamp();
  if (!at_stamp.matrix().allFinite()) {
    throw std::invalid_argument("TSDF integrator: the sensor pose at the stamp is not finite");
  }
  if (!checkHeight(at_stamp.translation().cast<float>(), n, &stats)) return stats;
  rays_.clear();
  rays_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    if (!sweep.isValid(i)) {
      ++stats.skipped_invalid;
      continue;
    }
    const Eigen::Vector3f& p = sweep.points[i];
    const float range = p.norm();
    if (!keepRange(range, &stats)) continue;
    const Eigen::Isometry3f& world_T_sensor = poses.at(i);
    if (!grid) {
      addRay(world_T_sensor.translation(), world_T_sensor * p, range, i);
      continue;
    }
    Footprint footprint;
    bool off_plane = false;
    const Eigen::Matrix3f& r = world_T_sensor.linear();
    const Eigen::Vector3f normal = r * gridNormal(sweep, i, range, &footprint, &off_plane);
    if (config_.normal_footprint) {
      footprint.a = r * footprint.a;
      footprint.b = r * footprint.b;
    } else {
      footprint = Footprint();
    }
    addRay(world_T_sensor.translation(), world_T_sensor * p, range, i, normal, footprint,
           off_plane);
  }
  castRays(sweep.intensity.empty() ? nullptr : &sweep.intensity,
           sweep.colors.empty() ? nullptr : &sweep.colors, &stats);
  return stats;
}

void TsdfIntegrator::castRays(const std::vector<float>* intensity,
                              const std::vector<common::Rgb>* colors, IntegrationStats* stats) {
  stats->integrated = rays_.size();
  if (rays_.empty()) return;
  RayCaster::Params params;
  params.voxel_size = layer_->voxelSize();
  params.voxels_per_side = layer_->voxelsPerSide();
  params.truncation = truncation_;
  params.drop_off = config_.weight_drop_off;
  params.carve = config_.carve_free_space;
  params.max_weight = config_.max_weight;

  // The result does not depend on the thread count, so small clouds use one.
  const int threads = rays_.size() < 1024 ? 1 : config_.threads;
  std::mutex layer_mutex;
  const float voxel = layer_->voxelSize();
  const float max_step = config_.footprint_max_voxels * voxel;
  const float front = std::min(truncation_, kFootprintFrontVoxels * voxel);
  auto work = [&](RayCaster* caster) {
    for (const Ray& ray : rays_) {
      const float* i = intensity ? &(*intensity)[ray.source] : nullptr;
      const common::Rgb* c = colors ? &(*colors)[ray.source] : nullptr;
      // The footprint's extent along a and b, m, at most max_step each.
      const Footprint& f = ray.footprint;
      float la = f.a.norm(), lb = f.b.norm();
      const float sa = la > max_step ? max_step / la : 1.0f;
      const float sb = lb > max_step ? max_step / lb : 1.0f;
      const float ea = (f.hi[0] - f.lo[0]) * la * sa, eb = (f.hi[1] - f.lo[1]) * lb * sb;
      if (ea <= voxel && eb <= voxel) {
        caster->cast(ray.origin, ray.point, ray.range, ray.normal, ray.weight, i, c, truncation_,
                     ray.behind);
        continue;
      }
      // Rays through the footprint a voxel apart or less, each with the ray's
      // weight (each crosses about the voxels a lone ray would); only the
      // central one reaches the whole truncation in front, the others the
      // voxels next to the surface. The rays to an open end (Footprint::open)
      // end at the surface.
      const int na = std::max(1, static_cast<int>(std::ceil(ea / voxel)));
      const int nb = std::max(1, static_cast<int>(std::ceil(eb / voxel)));
      const auto castAt = [&](float u, float v, bool open_end) {
        const Eigen::Vector3f q = ray.point + u * f.a + v * f.b;
        const float range = (q - ray.origin).norm();
        if (!(range > 0.0f)) return;
        const bool central = std::abs(u) + std::abs(v) < 1e-6f;
        caster->cast(ray.origin, q, range, ray.normal, ray.weight, i, c,
                     central ? truncation_ : front, open_end ? 0.0f : ray.behind);
      };
      const auto vAt = [&](int kb) {
        return sb * (f.lo[1] + (kb + 0.5f) / nb * (f.hi[1] - f.lo[1]));
      };
      for (int ka = 0; ka < na; ++ka) {
        const float u = sa * (f.lo[0] + (ka + 0.5f) / na * (f.hi[0] - f.lo[0]));
        for (int kb = 0; kb < nb; ++kb) castAt(u, vAt(kb), false);
        if (f.open[1] != 0.0f) castAt(u, sb * f.open[1], true);
      }
      if (f.open[0] != 0.0f) {
        for (int kb = 0; kb < nb; ++kb) castAt(sa * f.open[0], vAt(kb), true);
        if (f.open[1] != 0.0f) castAt(sa * f.open[0], sb * f.open[1], true);
      }
    }
  };
  std::vector<RayCaster> casters;
  casters.reserve(threads);
  for (int t = 0; t < threads; ++t) casters.emplace_back(layer_, &layer_mutex, params, t, threads);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, &casters[t]);
  work(&casters[0]);
  for (std::thread& th : pool) th.join();
  for (const RayCaster& c : casters) stats->voxel_updates += c.updates();
}

}  // namespace tsdf
}  // namespace hull_modelling

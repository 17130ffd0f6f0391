// Mesh refinement: repair to an oriented manifold, then CGAL Polygon Mesh
// Processing on a Surface_mesh for connected components and hole filling.
// Smoothing and colouring work on the plain triangle arrays.

#include "hull_modelling/mesh/refine.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/common/timing.h"
#include "refine_parallel.h"

namespace hull_modelling {
namespace mesh {

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using VertexIndex = SurfaceMesh::Vertex_index;
using FaceIndex = SurfaceMesh::Face_index;
using HalfedgeIndex = SurfaceMesh::Halfedge_index;

constexpr uint32_t kNoSource = std::numeric_limits<uint32_t>::max();

// ---------------------------------------------------------------------------
// Repair.

// A repaired triangle soup: every vertex refers to the input vertex it copies.
struct Soup {
  std::vector<uint32_t> source;
  std::vector<Eigen::Vector3i> triangles;
};

struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

void requireTriangles(const common::TriangleMesh& mesh) {
  if (mesh.triangles.empty()) throw std::invalid_argument("the mesh has no triangles");
  mesh.validate();
}

Soup repairSoup(const common::TriangleMesh& mesh, RefineReport* report) {
  requireTriangles(mesh);
  const std::vector<Eigen::Vector3f>& p = mesh.vertices.points;
  const size_t n_vertices = p.size();

  // Invalid triangles: a repeated vertex or a non-finite one.
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(mesh.triangles.size());
  size_t invalid = 0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const bool repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
    if (repeated || !p[t[0]].allFinite() || !p[t[1]].allFinite() || !p[t[2]].allFinite()) {
      ++invalid;
      continue;
    }
    tris.push_back(t);
  }

  // Duplicates: the same vertex set as an earlier triangle (either winding).
  std::vector<char> keep(tris.size(), 1);
  size_t duplicates = 0;
  {
    std::vector<std::pair<std::array<int, 3>, uint32_t>> sorted(tris.size());
    for (size_t i = 0; i < tris.size(); ++i) {
      std::array<int, 3> k{tris[i][0], tris[i][1], tris[i][2]};
      std::sort(k.begin(), k.end());
      sorted[i] = {k, static_cast<uint32_t>(i)};
    }
    std::sort(sorted.begin(), sorted.end());
    for (size_t i = 1; i < sorted.size(); ++i) {
      if (sorted[i].first == sorted[i - 1].first) {
        keep[sorted[i].second] = 0;
        ++duplicates;
      }
    }
  }

  // Directed edges, listed by their start vertex: the first triangle using one
  // keeps it, later ones are dropped.
  struct Half {
    uint32_t target, face, corner;  // corner: of the start vertex in the face
  };
  std::vector<uint32_t> out_offset(n_vertices + 1, 0);
  for (size_t i = 0; i < tris.size(); ++i) {
    if (!keep[i]) continue;
    for (int k = 0; k < 3; ++k) ++out_offset[tris[i][k] + 1];
  }
  std::partial_sum(out_offset.begin(), out_offset.end(), out_offset.begin());
  std::vector<Half> out(out_offset[n_vertices]);
  {
    std::vector<uint32_t> fill(out_offset.begin(), out_offset.end() - 1);
    for (size_t i = 0; i < tris.size(); ++i) {
      if (!keep[i]) continue;
      for (int k = 0; k < 3; ++k) {
        out[fill[tris[i][k]]++] = Half{static_cast<uint32_t>(tris[i][(k + 1) % 3]),
                                       static_cast<uint32_t>(i), static_cast<uint32_t>(k)};
      }
    }
  }
  size_t non_manifold = 0;
  for (size_t v = 0; v < n_vertices; ++v) {
    Half* begin = out.data() + out_offset[v];
    Half* end = out.data() + out_offset[v + 1];
    std::sort(begin, end, [](const Half& x, const Half& y) {
      return x.target != y.target ? x.target < y.target : x.face < y.face;
    });
    for (Half* h = begin + (begin != end ? 1 : 0); h < end; ++h) {
      if (h->target == (h - 1)->target && keep[h->face]) {
        keep[h->face] = 0;
        ++non_manifold;
      }
    }
  }

  if (tris.empty()) {
    throw std::invalid_argument("the mesh has no valid triangles (all " + std::to_string(invalid) +
                                " have a repeated or non-finite vertex)");
  }

  // Kept triangles, renumbered.
  std::vector<uint32_t> slot(tris.size(), kNoSource);
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(tris.size());
  for (size_t i = 0; i < tris.size(); ++i) {
    if (keep[i]) {
      slot[i] = static_cast<uint32_t>(kept.size());
      kept.push_back(tris[i]);
    }
  }

  // Fans: corners (triangle, vertex) joined across the edges around their
  // vertex; a vertex with several fans gets one copy per fan.
  UnionFind fans(kept.size() * 3);
  for (size_t f = 0; f < kept.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = kept[f][k], w = kept[f][(k + 1) % 3];
      // The twin w -> v, if a kept triangle has it.
      for (uint32_t j = out_offset[w]; j < out_offset[w + 1]; ++j) {
        const Half& h = out[j];
        if (h.target != v || !keep[h.face]) continue;
        const uint32_t g = slot[h.face];
        fans.unite(static_cast<uint32_t>(3 * f + k), 3 * g + (h.corner + 1) % 3);
        break;
      }
    }
  }

  // Used vertices keep their input order; copies for further fans follow.
  std::vector<uint32_t> primary(n_vertices, kNoSource);
  Soup soup;
  for (const Eigen::Vector3i& t : kept) {
    for (int k = 0; k < 3; ++k) primary[t[k]] = 0;
  }
  for (size_t v = 0; v < n_vertices; ++v) {
    if (primary[v] == 0) {
      primary[v] = static_cast<uint32_t>(soup.source.size());
      soup.source.push_back(static_cast<uint32_t>(v));
    }
  }
  const size_t used = soup.source.size();
  std::vector<char> primary_taken(n_vertices, 0);
  std::vector<uint32_t> vertex_of_fan(kept.size() * 3, kNoSource);
  soup.triangles.resize(kept.size());
  size_t split = 0;
  for (size_t f = 0; f < kept.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t root = fans.find(static_cast<uint32_t>(3 * f + k));
      const uint32_t v = kept[f][k];
      if (vertex_of_fan[root] == kNoSource) {
        if (!primary_taken[v]) {
          primary_taken[v] = 1;
          vertex_of_fan[root] = primary[v];
        } else {
          vertex_of_fan[root] = static_cast<uint32_t>(soup.source.size());
          soup.source.push_back(v);
          ++split;
        }
      }
      soup.triangles[f][k] = static_cast<int>(vertex_of_fan[root]);
    }
  }
  if (report) {
    report->invalid_triangles_removed += invalid;
    report->duplicate_triangles_removed += duplicates;
    report->non_manifold_triangles_removed += non_manifold;
    report->non_manifold_vertices_split += split;
    report->unreferenced_vertices_removed += n_vertices - used;
  }
  return soup;
}

// ---------------------------------------------------------------------------
// Surface_mesh with the source vertex of every vertex.

struct Work {
  SurfaceMesh sm;
  SurfaceMesh::Property_map<VertexIndex, uint32_t> source;
};

std::unique_ptr<Work> toSurfaceMesh(const Soup& soup, const common::PointCloud& vertices,
                                    RefineReport* report) {
  auto work = std::make_unique<Work>();
  SurfaceMesh& sm = work->sm;
  sm.reserve(soup.source.size(), soup.triangles.size() * 3 / 2 + 16, soup.triangles.size());
  work->source = sm.add_property_map<VertexIndex, uint32_t>("v:source", kNoSource).first;
  for (uint32_t s : soup.source) {
    const Eigen::Vector3f& q = vertices.points[s];
    const VertexIndex v = sm.add_vertex(Point(q.x(), q.y(), q.z()));
    work->source[v] = s;
  }
  size_t failed = 0;
  for (const Eigen::Vector3i& t : soup.triangles) {
    const FaceIndex f = sm.add_face(VertexIndex(t[0]), VertexIndex(t[1]), VertexIndex(t[2]));
    if (f == SurfaceMesh::null_face()) ++failed;
  }
  if (report) report->non_manifold_triangles_removed += failed;
  return work;
}

Eigen::Vector3d toEigen(const Point& q) { return Eigen::Vector3d(q.x(), q.y(), q.z()); }

double faceArea(const SurfaceMesh& sm, FaceIndex f) {
  const HalfedgeIndex h = sm.halfedge(f);
  const Eigen::Vector3d a = toEigen(sm.point(sm.source(h)));
  const Eigen::Vector3d b = toEigen(sm.point(sm.target(h)));
  const Eigen::Vector3d c = toEigen(sm.point(sm.target(sm.next(h))));
  return 0.5 * (b - a).cross(c - a).norm();
}

double edgeLength(const SurfaceMesh& sm, HalfedgeIndex h) {
  return (toEigen(sm.point(sm.target(h))) - toEigen(sm.point(sm.source(h)))).norm();
}

common::TriangleMesh fromSurfaceMesh(Work* work, const common::PointCloud& input) {
  SurfaceMesh& sm = work->sm;
  sm.collect_garbage();
  std::vector<uint32_t> index(sm.num_vertices(), kNoSource);
  std::vector<size_t> sources;
  sources.reserve(sm.number_of_vertices());
  std::vector<Eigen::Vector3f> points;
  points.reserve(sm.number_of_vertices());
  for (VertexIndex v : sm.vertices()) {
    if (sm.is_isolated(v)) continue;
    index[v.idx()] = static_cast<uint32_t>(sources.size());
    sources.push_back(work->source[v]);
    const Point& q = sm.point(v);
    points.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()),
                        static_cast<float>(q.z()));
  }
  common::TriangleMesh out;
  out.vertices = input.select(sources);
  out.vertices.points = std::move(points);
  out.triangles.reserve(sm.number_of_faces());
  for (FaceIndex f : sm.faces()) {
    // add_face(a, b, c) leaves halfedge(f) on c -> a: start the triple at a.
    const HalfedgeIndex h = sm.halfedge(f);
    out.triangles.emplace_back(index[sm.target(h).idx()], index[sm.target(sm.next(h)).idx()],
                               index[sm.source(h).idx()]);
  }
  return out;
}

// A border loop: one of its halfedges, its length and its vertices.
struct BorderLoop {
  HalfedgeIndex halfedge;
  double length = 0.0;
  std::vector<VertexIndex> vertices;
};

std::vector<BorderLoop> borderLoops(const SurfaceMesh& sm) {
  std::vector<BorderLoop> loops;
  std::vector<char> seen(sm.num_halfedges(), 0);
  for (HalfedgeIndex h : sm.halfedges()) {
    if (seen[h.idx()] || !sm.is_border(h)) continue;
    BorderLoop loop;
    loop.halfedge = h;
    HalfedgeIndex g = h;
    do {
      seen[g.idx()] = 1;
      loop.length += edgeLength(sm, g);
      loop.vertices.push_back(sm.target(g));
      g = sm.next(g);
    } while (g != h && !seen[g.idx()]);
    loops.push_back(std::move(loop));
  }
  return loops;
}

void removeComponents(Work* work, const RefineConfig& config, RefineReport* report) {
  SurfaceMesh& sm = work->sm;
  auto fcc = sm.add_property_map<FaceIndex, std::size_t>("f:component", 0).first;
  const size_t count = PMP::connected_components(sm, fcc);
  if (count == 0) {
    sm.remove_property_map(fcc);
    return;
  }
  std::vector<double> area(count, 0.0);
  std::vector<size_t> triangles(count, 0);
  for (FaceIndex f : sm.faces()) {
    area[fcc[f]] += faceArea(sm, f);
    ++triangles[fcc[f]];
  }
  size_t largest = 0;
  for (size_t c = 1; c < count; ++c) {
    if (area[c] > area[largest]) largest = c;
  }
  std::vector<std::size_t> remove;
  for (size_t c = 0; c < count; ++c) {
    if (c == largest) continue;
    const bool small_area = area[c] < config.min_component_area_fraction * area[largest];
    const bool few =
        triangles[c] < static_cast<size_t>(std::max(0, config.min_component_triangles));
    if (small_area || few) remove.push_back(c);
  }
  size_t removed_triangles = 0;
  double removed_area = 0.0;
  for (size_t c : remove) {
    removed_triangles += triangles[c];
    removed_area += area[c];
  }
  if (!remove.empty()) PMP::remove_connected_components(sm, remove, fcc);
  sm.remove_property_map(fcc);
  if (report) {
    report->ran_components = true;
    report->components_kept += count - remove.size();
    report->components_removed += remove.size();
    report->component_triangles_removed += removed_triangles;
    report->component_area_removed += removed_area;
  }
}

void fillHolesIn(Work* work, const RefineConfig& config, RefineReport* report) {
  SurfaceMesh& sm = work->sm;
  std::vector<BorderLoop> loops = borderLoops(sm);
  // A loop that spans half its part's area or more is the outline of a small
  // open patch, not a hole in a surface: it stays open.
  std::vector<char> outline(loops.size(), 0);
  {
    bool any = false;
    for (const BorderLoop& loop : loops) any |= loop.length <= config.max_hole_perimeter;
    if (any) {
      auto fcc = sm.add_property_map<FaceIndex, std::size_t>("f:component", 0).first;
      std::vector<double> area(PMP::connected_components(sm, fcc), 0.0);
      for (FaceIndex f : sm.faces()) area[fcc[f]] += faceArea(sm, f);
      for (size_t i = 0; i < loops.size(); ++i) {
        const BorderLoop& loop = loops[i];
        if (loop.length > config.max_hole_perimeter) continue;
        Eigen::Vector3d vector_area = Eigen::Vector3d::Zero();
        for (size_t k = 0; k < loop.vertices.size(); ++k) {
          const Eigen::Vector3d a = toEigen(sm.point(loop.vertices[k]));
          const Eigen::Vector3d b =
              toEigen(sm.point(loop.vertices[(k + 1) % loop.vertices.size()]));
          vector_area += 0.5 * a.cross(b);
        }
        const FaceIndex f = sm.face(sm.opposite(loop.halfedge));
        outline[i] = vector_area.norm() >= 0.5 * area[fcc[f]];
      }
      sm.remove_property_map(fcc);
    }
  }
  std::vector<double> open;
  size_t filled = 0, added_faces = 0, added_vertices = 0, not_faired = 0;
  for (size_t i = 0; i < loops.size(); ++i) {
    const BorderLoop& loop = loops[i];
    if (loop.length > config.max_hole_perimeter || loop.vertices.size() < 3 || outline[i]) {
      open.push_back(loop.length);
      continue;
    }
    std::vector<FaceIndex> faces;
    std::vector<VertexIndex> vertices;
    if (config.fair_holes) {
      const auto result = PMP::triangulate_refine_and_fair_hole(
          sm, loop.halfedge, std::back_inserter(faces), std::back_inserter(vertices));
      if (!std::get<0>(result) && !faces.empty()) ++not_faired;
    } else {
      PMP::triangulate_and_refine_hole(sm, loop.halfedge, std::back_inserter(faces),
                                       std::back_inserter(vertices));
    }
    if (faces.empty()) {
      open.push_back(loop.length);
      continue;
    }
    ++filled;
    added_faces += faces.size();
    added_vertices += vertices.size();
    // A new vertex takes the attributes of the nearest vertex of the border.
    for (VertexIndex v : vertices) {
      const Eigen::Vector3d q = toEigen(sm.point(v));
      double best = std::numeric_limits<double>::infinity();
      for (VertexIndex b : loop.vertices) {
        const double d = (toEigen(sm.point(b)) - q).squaredNorm();
        if (d < best) {
          best = d;
          work->source[v] = work->source[b];
        }
      }
    }
  }
  std::sort(open.rbegin(), open.rend());
  if (report) {
    report->ran_hole_filling = true;
    report->holes_filled += filled;
    report->hole_triangles_added += added_faces;
    report->hole_vertices_added += added_vertices;
    report->holes_not_faired += not_faired;
    report->open_hole_perimeters = open;
  }
}

// ---------------------------------------------------------------------------
// Smoothing on the triangle arrays.

// Neighbours of every vertex (compressed rows), and those joined to it by a
// border edge (an edge of one triangle).
struct Adjacency {
  std::vector<uint32_t> offset, neighbour;
  std::vector<uint32_t> border_offset, border;
};

Adjacency vertexAdjacency(const common::TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  std::vector<uint32_t> count(n + 1, 0);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) count[t[k] + 1] += 2;
  }
  std::partial_sum(count.begin(), count.end(), count.begin());
  std::vector<uint32_t> raw(count[n]);
  std::vector<uint32_t> fill(count.begin(), count.end() - 1);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      raw[fill[t[k]]++] = t[(k + 1) % 3];
      raw[fill[t[k]]++] = t[(k + 2) % 3];
    }
  }
  Adjacency adj;
  adj.offset.assign(n + 1, 0);
  adj.border_offset.assign(n + 1, 0);
  adj.neighbour.reserve(raw.size() / 2 + n);
  for (size_t v = 0; v < n; ++v) {
    auto begin = raw.begin() + count[v], end = raw.begin() + count[v + 1];
    std::sort(begin, end);
    for (auto it = begin; it != end;) {
      auto next = std::find_if(it, end, [&](uint32_t w) { return w != *it; });
      adj.neighbour.push_back(*it);
      if (next - it == 1) adj.border.push_back(*it);
      it = next;
    }
    adj.offset[v + 1] = static_cast<uint32_t>(adj.neighbour.size());
    adj.border_offset[v + 1] = static_cast<uint32_t>(adj.border.size());
  }
  return adj;
}

void taubin(const common::TriangleMesh& mesh, const RefineConfig& config,
            std::vector<Eigen::Vector3f>* points) {
  const Adjacency adj = vertexAdjacency(mesh);
  const size_t n = points->size();
  std::vector<Eigen::Vector3f> next(*points);
  const auto step = [&](double factor) {
    const std::vector<Eigen::Vector3f>& cur = *points;
    parallelRanges(n, [&](size_t begin, size_t end) {
      for (size_t v = begin; v < end; ++v) {
        const uint32_t b0 = adj.border_offset[v], b1 = adj.border_offset[v + 1];
        const uint32_t *first, *last;
        if (b1 > b0) {
          if (!config.smooth_border || b1 - b0 < 2) {
            next[v] = cur[v];
            continue;
          }
          first = adj.border.data() + b0;
          last = adj.border.data() + b1;
        } else {
          first = adj.neighbour.data() + adj.offset[v];
          last = adj.neighbour.data() + adj.offset[v + 1];
        }
        if (first == last) {
          next[v] = cur[v];
          continue;
        }
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (const uint32_t* w = first; w != last; ++w) sum += cur[*w].cast<double>();
        const Eigen::Vector3d x = cur[v].cast<double>();
        const Eigen::Vector3d mean = sum / static_cast<double>(last - first);
        next[v] = (x + factor * (mean - x)).cast<float>();
      }
    });
    points->swap(next);
  };
  for (int i = 0; i < config.smoothing_iterations; ++i) {
    step(config.taubin_lambda);
    step(config.taubin_mu);
  }
}

// Compressed rows of the triangles around every vertex.
void vertexFaces(const common::TriangleMesh& mesh, std::vector<uint32_t>* offset,
                 std::vector<uint32_t>* faces) {
  const size_t n = mesh.vertices.size();
  offset->assign(n + 1, 0);
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++(*offset)[t[k] + 1];
  }
  std::partial_sum(offset->begin(), offset->end(), offset->begin());
  faces->resize((*offset)[n]);
  std::vector<uint32_t> fill(offset->begin(), offset->end() - 1);
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) (*faces)[fill[mesh.triangles[f][k]]++] = static_cast<uint32_t>(f);
  }
}

// Bilateral normal filtering (Zheng et al. 2011) with the vertex update of Sun
// et al. 2007: the face normals are filtered over the faces sharing a vertex,
// then the vertices move to fit the filtered normals.
void bilateral(const common::TriangleMesh& mesh, const RefineConfig& config,
               std::vector<Eigen::Vector3f>* points) {
  const size_t nf = mesh.triangles.size();
  const size_t nv = points->size();
  std::vector<uint32_t> vf_offset, vf;
  vertexFaces(mesh, &vf_offset, &vf);
  // Faces sharing a vertex with each face.
  std::vector<uint32_t> ring_offset(nf + 1, 0), ring;
  {
    ring.reserve(nf * 13);
    std::vector<uint32_t> local;
    for (size_t f = 0; f < nf; ++f) {
      local.clear();
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = mesh.triangles[f][k];
        local.insert(local.end(), vf.begin() + vf_offset[v], vf.begin() + vf_offset[v + 1]);
      }
      std::sort(local.begin(), local.end());
      local.erase(std::unique(local.begin(), local.end()), local.end());
      ring.insert(ring.end(), local.begin(), local.end());
      ring_offset[f + 1] = static_cast<uint32_t>(ring.size());
    }
  }
  std::vector<Eigen::Vector3d> normal(nf), centroid(nf), filtered(nf);
  std::vector<double> area(nf);
  const auto faceGeometry = [&]() {
    const std::vector<Eigen::Vector3f>& p = *points;
    parallelRanges(nf, [&](size_t begin, size_t end) {
      for (size_t f = begin; f < end; ++f) {
        const Eigen::Vector3i& t = mesh.triangles[f];
        const Eigen::Vector3d a = p[t[0]].cast<double>(), b = p[t[1]].cast<double>(),
                              c = p[t[2]].cast<double>();
        const Eigen::Vector3d cr = (b - a).cross(c - a);
        const double len = cr.norm();
        area[f] = 0.5 * len;
        normal[f] = len > 0.0 ? Eigen::Vector3d(cr / len) : Eigen::Vector3d::Zero();
        centroid[f] = (a + b + c) / 3.0;
      }
    });
  };
  faceGeometry();
  double spacing_sum = 0.0;
  size_t spacing_count = 0;
  for (size_t f = 0; f < nf; ++f) {
    for (uint32_t j = ring_offset[f]; j < ring_offset[f + 1]; ++j) {
      if (ring[j] == f) continue;
      spacing_sum += (centroid[ring[j]] - centroid[f]).norm();
      ++spacing_count;
    }
  }
  const double sigma_s = std::max(
      1e-12, config.bilateral_sigma_spatial * spacing_sum / std::max<size_t>(1, spacing_count));
  const double inv_s = 1.0 / (2.0 * sigma_s * sigma_s);
  const double inv_r = 1.0 / (2.0 * config.bilateral_sigma_normal * config.bilateral_sigma_normal);
  for (int it = 0; it < config.smoothing_iterations; ++it) {
    parallelRanges(nf, [&](size_t begin, size_t end) {
      for (size_t f = begin; f < end; ++f) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (uint32_t j = ring_offset[f]; j < ring_offset[f + 1]; ++j) {
          const uint32_t g = ring[j];
          const double ws = std::exp(-(centroid[g] - centroid[f]).squaredNorm() * inv_s);
          const double wr = std::exp(-(normal[g] - normal[f]).squaredNorm() * inv_r);
          sum += area[g] * ws * wr * normal[g];
        }
        const double len = sum.norm();
        filtered[f] = len > 0.0 ? Eigen::Vector3d(sum / len) : normal[f];
      }
    });
    normal.swap(filtered);
  }
  std::vector<Eigen::Vector3f> next(*points);
  for (int it = 0; it < config.bilateral_vertex_iterations; ++it) {
    const std::vector<Eigen::Vector3f>& p = *points;
    parallelRanges(nf, [&](size_t begin, size_t end) {
      for (size_t f = begin; f < end; ++f) {
        const Eigen::Vector3i& t = mesh.triangles[f];
        centroid[f] =
            (p[t[0]].cast<double>() + p[t[1]].cast<double>() + p[t[2]].cast<double>()) / 3.0;
      }
    });
    parallelRanges(nv, [&](size_t begin, size_t end) {
      for (size_t v = begin; v < end; ++v) {
        const uint32_t f0 = vf_offset[v], f1 = vf_offset[v + 1];
        if (f1 == f0) continue;
        const Eigen::Vector3d x = p[v].cast<double>();
        Eigen::Vector3d move = Eigen::Vector3d::Zero();
        for (uint32_t j = f0; j < f1; ++j) {
          const uint32_t f = vf[j];
          move += normal[f] * normal[f].dot(centroid[f] - x);
        }
        next[v] = (x + move / static_cast<double>(f1 - f0)).cast<float>();
      }
    });
    points->swap(next);
  }
}

void smoothInPlace(common::TriangleMesh* mesh, const RefineConfig& config, RefineReport* report) {
  if (report) {
    report->smoothing = config.smoothing;
    report->smoothing_iterations = config.smoothing_iterations;
  }
  if (config.smoothing == SmoothingMethod::kNone || mesh->triangles.empty()) return;
  std::vector<Eigen::Vector3f> points = mesh->vertices.points;
  if (config.smoothing == SmoothingMethod::kTaubin) {
    taubin(*mesh, config, &points);
  } else {
    bilateral(*mesh, config, &points);
  }
  double sum = 0.0, max = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    const double d = (points[i] - mesh->vertices.points[i]).cast<double>().norm();
    sum += d;
    max = std::max(max, d);
  }
  mesh->vertices.points = std::move(points);
  if (!mesh->vertices.normals.empty()) computeVertexNormals(mesh);
  if (report) {
    report->mean_displacement = mesh->vertices.empty() ? 0.0 : sum / mesh->vertices.size();
    report->max_displacement = max;
  }
}

// ---------------------------------------------------------------------------
// Report text.

std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...) {
  char buffer[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buffer, sizeof(buffer), fmt, args);
  va_end(args);
  return buffer;
}

std::string metres(double m) {
  if (m < 0.01) return format("%.2f mm", m * 1e3);
  if (m < 1.0) return format("%.1f mm", m * 1e3);
  return format("%.3f m", m);
}

}  // namespace

// ---------------------------------------------------------------------------

SmoothingMethod parseSmoothingMethod(const std::string& name) {
  if (name == "none") return SmoothingMethod::kNone;
  if (name == "taubin") return SmoothingMethod::kTaubin;
  if (name == "bilateral") return SmoothingMethod::kBilateral;
  throw std::invalid_argument("unknown smoothing '" + name +
                              "' (expected none, taubin or bilateral)");
}

std::string toString(SmoothingMethod method) {
  switch (method) {
    case SmoothingMethod::kNone:
      return "none";
    case SmoothingMethod::kTaubin:
      return "taubin";
    case SmoothingMethod::kBilateral:
      return "bilateral";
  }
  return "?";
}

ColourMode parseColourMode(const std::string& name) {
  if (name == "keep") return ColourMode::kKeep;
  if (name == "height") return ColourMode::kHeight;
  if (name == "distance") return ColourMode::kDistance;
  if (name == "intensity") return ColourMode::kIntensity;
  if (name == "uniform") return ColourMode::kUniform;
  throw std::invalid_argument("unknown colour mode '" + name +
                              "' (expected keep, height, distance, intensity or uniform)");
}

std::string toString(ColourMode mode) {
  switch (mode) {
    case ColourMode::kKeep:
      return "keep";
    case ColourMode::kHeight:
      return "height";
    case ColourMode::kDistance:
      return "distance";
    case ColourMode::kIntensity:
      return "intensity";
    case ColourMode::kUniform:
      return "uniform";
  }
  return "?";
}

void validateConfig(const RefineConfig& c) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument(what); };
  if (!(c.min_component_area_fraction >= 0.0 && c.min_component_area_fraction <= 1.0)) {
    fail("min_component_area_fraction must be in [0, 1]");
  }
  if (c.min_component_triangles < 0) fail("min_component_triangles must be >= 0");
  if (!(c.max_hole_perimeter >= 0.0) || !std::isfinite(c.max_hole_perimeter)) {
    fail("max_hole_perimeter must be a finite length >= 0");
  }
  if (c.smoothing_iterations < 0) fail("smoothing_iterations must be >= 0");
  if (c.smoothing == SmoothingMethod::kTaubin) {
    if (!(c.taubin_lambda > 0.0 && c.taubin_lambda < 1.0)) fail("taubin_lambda must be in (0, 1)");
    if (!(c.taubin_mu < -c.taubin_lambda && c.taubin_mu > -1.0)) {
      fail("taubin_mu must be in (-1, -taubin_lambda) so that smoothing does not shrink");
    }
  }
  if (c.smoothing == SmoothingMethod::kBilateral) {
    if (!(c.bilateral_sigma_normal > 0.0)) fail("bilateral_sigma_normal must be > 0");
    if (!(c.bilateral_sigma_spatial > 0.0)) fail("bilateral_sigma_spatial must be > 0");
    if (c.bilateral_vertex_iterations < 0) fail("bilateral_vertex_iterations must be >= 0");
  }
  if (!std::isfinite(c.color_min) || !std::isfinite(c.color_max)) {
    fail("color_min and color_max must be finite");
  }
}

common::TriangleMesh repairMesh(const common::TriangleMesh& mesh, RefineReport* report) {
  const Soup soup = repairSoup(mesh, report);
  // Triangles that Surface_mesh would refuse are dropped here too.
  std::unique_ptr<Work> work = toSurfaceMesh(soup, mesh.vertices, report);
  return fromSurfaceMesh(work.get(), mesh.vertices);
}

common::TriangleMesh removeSmallComponents(const common::TriangleMesh& mesh,
                                           const RefineConfig& config, RefineReport* report) {
  validateConfig(config);
  std::unique_ptr<Work> work = toSurfaceMesh(repairSoup(mesh, report), mesh.vertices, report);
  removeComponents(work.get(), config, report);
  return fromSurfaceMesh(work.get(), mesh.vertices);
}

common::TriangleMesh fillHoles(const common::TriangleMesh& mesh, const RefineConfig& config,
                               RefineReport* report) {
  validateConfig(config);
  std::unique_ptr<Work> work = toSurfaceMesh(repairSoup(mesh, report), mesh.vertices, report);
  fillHolesIn(work.get(), config, report);
  common::TriangleMesh out = fromSurfaceMesh(work.get(), mesh.vertices);
  if (!out.vertices.normals.empty()) computeVertexNormals(&out);
  return out;
}

common::TriangleMesh smoothMesh(const common::TriangleMesh& mesh, const RefineConfig& config,
                                RefineReport* report) {
  validateConfig(config);
  mesh.validate();
  common::TriangleMesh out = mesh;
  smoothInPlace(&out, config, report);
  return out;
}

std::vector<double> borderLoopLengths(const common::TriangleMesh& mesh) {
  std::unique_ptr<Work> work = toSurfaceMesh(repairSoup(mesh, nullptr), mesh.vertices, nullptr);
  std::vector<double> lengths;
  for (const BorderLoop& loop : borderLoops(work->sm)) lengths.push_back(loop.length);
  std::sort(lengths.rbegin(), lengths.rend());
  return lengths;
}

void computeVertexNormals(common::TriangleMesh* mesh) {
  const std::vector<Eigen::Vector3f>& p = mesh->vertices.points;
  std::vector<Eigen::Vector3d> sum(p.size(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3i& t : mesh->triangles) {
    const Eigen::Vector3d a = p[t[0]].cast<double>();
    const Eigen::Vector3d n = (p[t[1]].cast<double>() - a).cross(p[t[2]].cast<double>() - a);
    for (int k = 0; k < 3; ++k) sum[t[k]] += n;
  }
  std::vector<Eigen::Vector3f>& normals = mesh->vertices.normals;
  normals.resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    const double len = sum[i].norm();
    normals[i] =
        len > 0.0 ? Eigen::Vector3f((sum[i] / len).cast<float>()) : Eigen::Vector3f::Zero();
  }
}

void colourMesh(common::TriangleMesh* mesh, const RefineConfig& config,
                const DistanceReference* reference, RefineReport* report) {
  if (report) report->color_mode = config.color_mode;
  common::PointCloud& v = mesh->vertices;
  if (config.color_mode == ColourMode::kKeep) return;
  if (config.color_mode == ColourMode::kUniform) {
    v.colors.assign(v.size(), config.uniform_color);
    return;
  }
  std::vector<double> values(v.size());
  if (config.color_mode == ColourMode::kHeight) {
    for (size_t i = 0; i < v.size(); ++i) values[i] = v.points[i].z();
  } else if (config.color_mode == ColourMode::kIntensity) {
    if (v.intensity.size() != v.size()) {
      throw std::invalid_argument("color_mode intensity: the mesh has no intensity attribute");
    }
    for (size_t i = 0; i < v.size(); ++i) values[i] = v.intensity[i];
  } else {
    std::unique_ptr<DistanceReference> loaded;
    if (reference == nullptr) {
      if (config.color_reference.empty()) {
        throw std::invalid_argument("color_mode distance needs a reference (color_reference)");
      }
      loaded = std::make_unique<DistanceReference>(DistanceReference::load(config.color_reference));
      reference = loaded.get();
    }
    values = reference->distances(v.points);
  }
  double lo = config.color_min, hi = config.color_max;
  if (!(lo < hi)) {
    lo = std::numeric_limits<double>::infinity();
    hi = -lo;
    for (double x : values) {
      if (!std::isfinite(x)) continue;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    if (!(lo <= hi)) lo = hi = 0.0;
  }
  const double span = hi - lo;
  v.colors.resize(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    const double t = span > 0.0 ? (values[i] - lo) / span : 0.0;
    v.colors[i] = colourMap(config.color_map, std::isfinite(values[i]) ? t : 0.0);
  }
  if (report) {
    report->color_min = lo;
    report->color_max = hi;
  }
}

common::TriangleMesh refineMesh(const common::TriangleMesh& mesh, const RefineConfig& config,
                                RefineReport* report, const DistanceReference* reference,
                                bool show_progress) {
  common::Stopwatch watch;
  validateConfig(config);
  requireTriangles(mesh);
  RefineReport local;
  RefineReport& r = report ? *report : local;
  r = RefineReport();
  r.input_vertices = mesh.vertices.size();
  r.input_triangles = mesh.triangles.size();
  // Fail on the colour inputs before the work.
  std::unique_ptr<DistanceReference> loaded;
  if (config.color_mode == ColourMode::kDistance && reference == nullptr) {
    if (config.color_reference.empty()) {
      throw std::invalid_argument("color_mode distance needs a reference (color_reference)");
    }
    loaded = std::make_unique<DistanceReference>(DistanceReference::load(config.color_reference));
    reference = loaded.get();
  }
  if (config.color_mode == ColourMode::kIntensity &&
      mesh.vertices.intensity.size() != mesh.vertices.size()) {
    throw std::invalid_argument("color_mode intensity: the mesh has no intensity attribute");
  }

  common::ProgressReporter progress("refine mesh", 5, !show_progress);
  common::Stopwatch step;
  const auto lap = [&step, &progress](double* seconds) {
    *seconds += step.seconds();
    step.restart();
    progress.increment();
  };
  std::unique_ptr<Work> work = toSurfaceMesh(repairSoup(mesh, &r), mesh.vertices, &r);
  lap(&r.repair_seconds);
  if (config.remove_small_components) removeComponents(work.get(), config, &r);
  lap(&r.components_seconds);
  if (config.fill_holes) fillHolesIn(work.get(), config, &r);
  lap(&r.holes_seconds);
  common::TriangleMesh out = fromSurfaceMesh(work.get(), mesh.vertices);
  work.reset();
  r.repair_seconds += step.seconds();
  step.restart();
  smoothInPlace(&out, config, &r);
  if (!out.vertices.normals.empty() && config.smoothing == SmoothingMethod::kNone &&
      r.hole_vertices_added + r.hole_triangles_added > 0) {
    computeVertexNormals(&out);
  }
  lap(&r.smoothing_seconds);
  colourMesh(&out, config, reference, &r);
  lap(&r.colour_seconds);
  progress.finish();
  r.output_vertices = out.vertices.size();
  r.output_triangles = out.triangles.size();
  r.seconds = watch.seconds();
  return out;
}

std::string formatRefineReport(const RefineReport& r) {
  std::string s;
  s += format("input: %zu triangles, %zu vertices\n", r.input_triangles, r.input_vertices);
  const size_t dropped = r.invalid_triangles_removed + r.duplicate_triangles_removed +
                         r.non_manifold_triangles_removed;
  if (dropped + r.non_manifold_vertices_split == 0) {
    s += "repair: nothing to repair\n";
  } else {
    s += format(
        "repair: %zu triangles removed (%zu degenerate, %zu duplicate, %zu on non-manifold "
        "edges), %zu non-manifold vertices split\n",
        dropped, r.invalid_triangles_removed, r.duplicate_triangles_removed,
        r.non_manifold_triangles_removed, r.non_manifold_vertices_split);
  }
  if (!r.ran_components) {
    s += "components: off\n";
  } else {
    s += format("components: %zu removed (%zu triangles, %.3f m^2), %zu kept\n",
                r.components_removed, r.component_triangles_removed, r.component_area_removed,
                r.components_kept);
  }
  if (!r.ran_hole_filling) {
    s += "holes: off\n";
  } else {
    s += format("holes: %zu filled (%zu triangles, %zu vertices added", r.holes_filled,
                r.hole_triangles_added, r.hole_vertices_added);
    if (r.holes_not_faired > 0) s += format(", %zu not faired", r.holes_not_faired);
    s += format("), %zu left open", r.holesLeftOpen());
    if (!r.open_hole_perimeters.empty()) {
      s += " (perimeters ";
      const size_t shown = std::min<size_t>(r.open_hole_perimeters.size(), 5);
      for (size_t i = 0; i < shown; ++i) {
        s += (i ? ", " : "") + format("%.2f m", r.open_hole_perimeters[i]);
      }
      if (shown < r.open_hole_perimeters.size()) s += ", ...";
      s += ")";
    }
    s += "\n";
  }
  if (r.smoothing == SmoothingMethod::kNone) {
    s += "smoothing: off\n";
  } else {
    s += format("smoothing: %s, %d iterations, vertices moved mean %s, max %s\n",
                toString(r.smoothing).c_str(), r.smoothing_iterations,
                metres(r.mean_displacement).c_str(), metres(r.max_displacement).c_str());
  }
  if (r.color_mode == ColourMode::kKeep) {
    s += "colour: kept\n";
  } else if (r.color_mode == ColourMode::kUniform) {
    s += "colour: uniform\n";
  } else {
    s += format("colour: %s over [%.4g, %.4g]\n", toString(r.color_mode).c_str(), r.color_min,
                r.color_max);
  }
  s += format(
      "output: %zu triangles, %zu vertices in %.2f s (repair %.2f, components %.2f, holes %.2f, "
      "smoothing %.2f, colour %.2f)\n",
      r.output_triangles, r.output_vertices, r.seconds, r.repair_seconds, r.components_seconds,
      r.holes_seconds, r.smoothing_seconds, r.colour_seconds);
  return s;
}

}  // namespace mesh
}  // namespace hull_modelling

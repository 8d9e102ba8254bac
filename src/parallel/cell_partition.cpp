#include "ddem/parallel/cell_partition.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "ddem/neighbor/neighbor.hpp"
#include "ddem/parallel/collective.hpp"
#include "ddem/parallel/halo.hpp"
#include "ddem/parallel/migration.hpp"

namespace ddem {

namespace {

// Spreads the low 21 bits of v to every third bit (for Morton keys).
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

std::int64_t coordinate(const CellGrid& g, const Vec3& x, int k) {
  const double c = std::floor((x[k] - g.lo[k]) / g.cell);
  if (!(c > 0)) return 0;  // also NaN
  return std::min<std::int64_t>(g.dims[k] - 1,
                                c >= 9e18 ? g.dims[k] - 1 : static_cast<std::int64_t>(c));
}

// One vertex of the coarse graph as a rank contributes it.
struct CellVertex {
  std::int64_t cell;
  std::int64_t particles;
  std::int64_t weight;
};
struct CellEdge {
  std::int64_t u, v;  // u < v
  std::int64_t weight;
};

// The coarse graph assembled on rank 0: vertices in cell order, contributions summed.
struct CoarseGraph {
  std::vector<std::int64_t> cell, particles;
  std::vector<idx_t> vwgt, xadj, adjncy, adjwgt;
};

// Contributions to the same cell (edge) summed into one, in cell (edge) order. Integer sums:
// the result does not depend on how the contributions were split or ordered.
std::vector<CellVertex> merged_vertices(std::vector<CellVertex> vertices) {
  std::sort(vertices.begin(), vertices.end(),
            [](const CellVertex& l, const CellVertex& r) { return l.cell < r.cell; });
  std::vector<CellVertex> merged;
  for (const CellVertex& v : vertices) {
    if (!merged.empty() && merged.back().cell == v.cell) {
      merged.back().particles += v.particles;
      merged.back().weight += v.weight;
    } else {
      merged.push_back(v);
    }
  }
  return merged;
}

std::vector<CellEdge> merged_edges(std::vector<CellEdge> edges) {
  std::sort(edges.begin(), edges.end(), [](const CellEdge& l, const CellEdge& r) {
    return l.u != r.u ? l.u < r.u : l.v < r.v;
  });
  std::vector<CellEdge> merged;
  for (const CellEdge& e : edges) {
    if (!merged.empty() && merged.back().u == e.u && merged.back().v == e.v)
      merged.back().weight += e.weight;
    else
      merged.push_back(e);
  }
  return merged;
}

CoarseGraph assemble(std::vector<CellVertex> vertices, std::vector<CellEdge> edges) {
  CoarseGraph g;
  for (const CellVertex& v : merged_vertices(std::move(vertices))) {
    g.cell.push_back(v.cell);
    g.particles.push_back(v.particles);
    g.vwgt.push_back(static_cast<idx_t>(v.weight));
  }
  const auto index = [&](std::int64_t cell) {
    return static_cast<idx_t>(std::lower_bound(g.cell.begin(), g.cell.end(), cell) -
                              g.cell.begin());
  };
  const std::vector<CellEdge> merged = merged_edges(std::move(edges));
  const std::size_t n = g.cell.size();
  std::vector<idx_t> degree(n, 0);
  for (const CellEdge& e : merged) ++degree[index(e.u)], ++degree[index(e.v)];
  g.xadj.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) g.xadj[i + 1] = g.xadj[i] + degree[i];
  g.adjncy.resize(static_cast<std::size_t>(g.xadj[n]));
  g.adjwgt.resize(g.adjncy.size());
  std::vector<idx_t> fill(g.xadj.begin(), g.xadj.end() - 1);
  for (const CellEdge& e : merged) {
    const idx_t a = index(e.u), b = index(e.v);
    g.adjncy[fill[a]] = b, g.adjwgt[fill[a]++] = static_cast<idx_t>(e.weight);
    g.adjncy[fill[b]] = a, g.adjwgt[fill[b]++] = static_cast<idx_t>(e.weight);
  }
  return g;
}

// Part of every vertex (METIS k-way; with no more vertices than parts, vertex k gets part k).
std::vector<int> partition_graph(CoarseGraph& g, int parts, std::int64_t& edge_cut) {
  const std::size_t n = g.cell.size();
  std::vector<idx_t> part(n, 0);
  edge_cut = 0;
  if (n <= static_cast<std::size_t>(parts)) {
    std::iota(part.begin(), part.end(), 0);
  } else if (parts > 1) {
    idx_t nvtxs = static_cast<idx_t>(n), ncon = 1, nparts = parts, objval = 0;
    idx_t options[METIS_NOPTIONS];
    METIS_SetDefaultOptions(options);
    options[METIS_OPTION_SEED] = 12345;  // reproducible partitions
    // The best of three partitions: one is sometimes trapped in a worse surface (specimen 1 on
    // 2 parts: a cut along the cylinder's axis, 23% more ghosts than across it). Each try takes
    // rank 0 about 1.2 s per 216,000 vertices here, so above 500,000 cells (1.3e8 particles)
    // one try only.
    options[METIS_OPTION_NCUTS] = nvtxs <= 500000 ? 3 : 1;
    const int status = METIS_PartGraphKway(&nvtxs, &ncon, g.xadj.data(), g.adjncy.data(),
                                           g.vwgt.data(), nullptr, g.adjwgt.data(), &nparts,
                                           nullptr, nullptr, options, &objval, part.data());
    if (status != METIS_OK)
      throw std::runtime_error("partition: METIS_PartGraphKway failed with status " +
                               std::to_string(status));
    edge_cut = objval;
  }
  if (n <= static_cast<std::size_t>(parts))  // cut of the trivial assignment: every edge
    for (auto w : g.adjwgt) edge_cut += w;
  if (n <= static_cast<std::size_t>(parts)) edge_cut /= 2;
  return {part.begin(), part.end()};
}

}  // namespace

std::int64_t CellGrid::cell_of(const Vec3& x) const {
  return (coordinate(*this, x, 2) * dims[1] + coordinate(*this, x, 1)) * dims[0] +
         coordinate(*this, x, 0);
}

std::uint64_t CellGrid::morton_of(const Vec3& x) const {
  return spread3(static_cast<std::uint64_t>(coordinate(*this, x, 0))) |
         spread3(static_cast<std::uint64_t>(coordinate(*this, x, 1))) << 1 |
         spread3(static_cast<std::uint64_t>(coordinate(*this, x, 2))) << 2;
}

CellGrid make_cell_grid(MPI_Comm comm, const ParticleStore& p, std::int64_t n_global, int parts,
                        std::int64_t particles_per_cell) {
  double box[6];  // -lo, hi: one max reduction
  for (int k = 0; k < 3; ++k) box[k] = box[3 + k] = std::numeric_limits<double>::lowest();
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (int k = 0; k < 3; ++k) {
      box[k] = std::max(box[k], -p.x[i][k]);
      box[3 + k] = std::max(box[3 + k], p.x[i][k]);
    }
  global_max_in_place(comm, box, 6);
  CellGrid g;
  if (n_global <= 0 || !(box[0] > std::numeric_limits<double>::lowest())) return g;
  double extent[3], largest = 0;
  for (int k = 0; k < 3; ++k) {
    g.lo[k] = -box[k];
    extent[k] = box[3 + k] + box[k];
    if (!std::isfinite(extent[k])) throw std::runtime_error("partition: non-finite position");
    largest = std::max(largest, extent[k]);
  }
  const double target = static_cast<double>(std::min<std::int64_t>(
      n_global, std::max<std::int64_t>(n_global / std::max<std::int64_t>(1, particles_per_cell),
                                       64 * std::int64_t{parts > 0 ? parts : size_of(comm)})));
  if (!(largest > 0)) return g;  // every particle at one point: one cell
  // Cubic cells; shrink or grow the edge until the box holds about `target` cells.
  g.cell = largest / std::cbrt(target);
  const auto cells = [&](double h) {
    double n = 1;
    for (double e : extent) n *= std::max(1.0, std::ceil(e / h));
    return n;
  };
  for (int it = 0; it < 200 && cells(g.cell) < 0.5 * target; ++it) g.cell *= 0.9;
  for (int it = 0; it < 200 && cells(g.cell) > 2.0 * target; ++it) g.cell *= 1.1;
  for (int k = 0; k < 3; ++k)
    g.dims[k] = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(extent[k] / g.cell)));
  return g;
}

std::vector<int> curve_destinations(MPI_Comm comm, const ParticleStore& p, const CellGrid& grid) {
  const int size = size_of(comm);
  std::vector<int> dest(p.n_owned, 0);
  if (size == 1) return dest;
  // Particles per cell over all ranks (the grid has O(N / particles_per_cell) cells).
  const std::int64_t n_cells = grid.n_cells();
  std::vector<std::int64_t> count(static_cast<std::size_t>(n_cells), 0);
  for (std::size_t i = 0; i < p.n_owned; ++i)
    ++count[static_cast<std::size_t>(grid.cell_of(p.x[i]))];
  global_sum_in_place(comm, count.data(), count.size());
  // Cells along the Morton curve; a cell goes to the rank where its first particle falls.
  std::vector<std::pair<std::uint64_t, std::int64_t>> curve;  // (key, cell)
  for (std::int64_t c = 0; c < n_cells; ++c) {
    if (count[static_cast<std::size_t>(c)] == 0) continue;
    const std::int64_t ix = c % grid.dims[0], iy = (c / grid.dims[0]) % grid.dims[1],
                       iz = c / (grid.dims[0] * grid.dims[1]);
    curve.push_back({spread3(static_cast<std::uint64_t>(ix)) |
                         spread3(static_cast<std::uint64_t>(iy)) << 1 |
                         spread3(static_cast<std::uint64_t>(iz)) << 2,
                     c});
  }
  std::sort(curve.begin(), curve.end());
  std::int64_t total = 0;
  for (const auto& [key, c] : curve) total += count[static_cast<std::size_t>(c)];
  std::vector<int> rank_of_cell(static_cast<std::size_t>(n_cells), 0);
  std::int64_t before = 0;
  for (const auto& [key, c] : curve) {
    rank_of_cell[static_cast<std::size_t>(c)] = static_cast<int>(
        std::min<std::int64_t>(size - 1, before * size / std::max<std::int64_t>(1, total)));
    before += count[static_cast<std::size_t>(c)];
  }
  for (std::size_t i = 0; i < p.n_owned; ++i)
    dest[i] = rank_of_cell[static_cast<std::size_t>(grid.cell_of(p.x[i]))];
  return dest;
}

namespace {

// Every local particle's pair partners (local indices) in compressed rows: an owned
// particle's all of them, a ghost's those on this rank.
struct Partners {
  std::vector<std::size_t> begin;  // p.size() + 1
  std::vector<std::uint32_t> index;
};

Partners partners_of(const ParticleStore& p, const std::vector<CandidatePair>& pairs) {
  Partners g;
  g.begin.assign(p.size() + 1, 0);
  for (const CandidatePair& pr : pairs) ++g.begin[pr.a + 1], ++g.begin[pr.b + 1];
  for (std::size_t i = 0; i < p.size(); ++i) g.begin[i + 1] += g.begin[i];
  g.index.resize(g.begin[p.size()]);
  std::vector<std::size_t> fill(g.begin.begin(), g.begin.end() - 1);
  for (const CandidatePair& pr : pairs) {
    g.index[fill[pr.a]++] = pr.b;
    g.index[fill[pr.b]++] = pr.a;
  }
  return g;
}

// Work of every part, doubled so that it stays an integer: 2 per particle, 1 per pair inside
// the part (half from each end), 2 per pair to another part (both ranks evaluate it). The sum
// over the ranks; `part` must hold the ghosts' parts too.
std::vector<std::int64_t> doubled_work(MPI_Comm comm, const ParticleStore& p, const Partners& g,
                                       const std::vector<double>& part, int parts) {
  std::vector<std::int64_t> work(static_cast<std::size_t>(parts), 0);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    std::int64_t w = 2;
    for (std::size_t k = g.begin[i]; k < g.begin[i + 1]; ++k)
      w += part[g.index[k]] == part[i] ? 1 : 2;
    work[static_cast<std::size_t>(part[i])] += w;
  }
  global_sum_in_place(comm, work.data(), work.size());
  return work;
}

double imbalance_of(const std::vector<std::int64_t>& work) {
  double sum = 0, max = 0;
  for (std::int64_t w : work) {
    sum += static_cast<double>(w);
    max = std::max(max, static_cast<double>(w));
  }
  return sum > 0 ? max / (sum / static_cast<double>(work.size())) : 1.0;
}

// Diffusion weights (smooth_parts): K (part, weight) entries per local particle, stored as
// doubles (part < 0: unused). The weights are integers below 2^53 (at most W times the degree
// plus one, times W), so every sum is exact and the order of the partners does not matter.
constexpr std::size_t kEntries = 4, kWidth = 2 * kEntries;
constexpr std::int64_t kWeightUnit = std::int64_t{1} << 16;

// Particle i's new entries into `out`: its own and its partners' weights summed per part, the
// kEntries heaviest (ties: the lower part) normalised to kWeightUnit; a weight below 1/64 of
// it is dropped, so that the band of particles with more than one part stays about a cell
// wide instead of spreading over the whole part. `sum` is scratch.
void merged_weights(const Partners& g, const std::vector<double>& weights, std::size_t i,
                    double* out, std::vector<std::pair<int, std::int64_t>>& sum) {
  sum.clear();
  const auto add = [&](std::size_t j) {
    for (std::size_t e = 0; e < kEntries && weights[kWidth * j + 2 * e] >= 0; ++e) {
      const int q = static_cast<int>(weights[kWidth * j + 2 * e]);
      const auto w = static_cast<std::int64_t>(weights[kWidth * j + 2 * e + 1]);
      const auto at =
          std::find_if(sum.begin(), sum.end(), [q](const auto& s) { return s.first == q; });
      if (at == sum.end())
        sum.push_back({q, w});
      else
        at->second += w;
    }
  };
  add(i);
  for (std::size_t k = g.begin[i]; k < g.begin[i + 1]; ++k) add(g.index[k]);
  for (std::size_t a = 1; a < sum.size(); ++a)  // insertion sort: a few entries
    for (std::size_t b = a;
         b > 0 && (sum[b].second > sum[b - 1].second ||
                   (sum[b].second == sum[b - 1].second && sum[b].first < sum[b - 1].first));
         --b)
      std::swap(sum[b], sum[b - 1]);
  if (sum.size() > kEntries) sum.resize(kEntries);
  std::int64_t total = 0;
  for (const auto& s : sum) total += s.second;
  std::size_t kept = 0;
  for (const auto& s : sum)
    if (const std::int64_t w = s.second * kWeightUnit / total; w >= kWeightUnit / 64) {
      out[2 * kept] = s.first;
      out[2 * kept++ + 1] = static_cast<double>(w);
    }
  for (std::size_t e = kept; e < kEntries; ++e) out[2 * e] = -1.0, out[2 * e + 1] = 0.0;
}

// The weights of every local particle after `iterations` diffusion steps from `part`. An
// update depends only on the weights of the particle and its partners, so only the particles
// next to one whose weights changed get one: at the start, the ends of the pairs split between
// parts (inside a part the weights stay those of the part).
std::vector<double> diffused_weights(ParticleStore& p, const Partners& g,
                                     const std::vector<CandidatePair>& pairs, Halo& halo,
                                     const std::vector<double>& part, int iterations) {
  const std::size_t n = p.size();
  std::vector<double> weights(kWidth * n, -1.0);
  for (std::size_t i = 0; i < n; ++i) {
    weights[kWidth * i] = part[i];
    weights[kWidth * i + 1] = static_cast<double>(kWeightUnit);
  }
  std::vector<char> due(p.n_owned, 0);
  const auto make_due = [&](std::size_t i) {
    if (i < p.n_owned) due[i] = 1;
  };
  for (const CandidatePair& pr : pairs)
    if (part[pr.a] != part[pr.b]) make_due(pr.a), make_due(pr.b);
  std::vector<std::uint32_t> due_list, changed;
  std::vector<double> updated, ghosts_before;
  std::vector<std::pair<int, std::int64_t>> sum;
  for (int it = 0; it < iterations; ++it) {
    due_list.clear();  // in memory order (a scan of the flags is cheaper than a sort)
    for (std::size_t i = 0; i < p.n_owned; ++i)
      if (due[i]) due_list.push_back(static_cast<std::uint32_t>(i));
    updated.resize(kWidth * due_list.size());
    for (std::size_t d = 0; d < due_list.size(); ++d)
      merged_weights(g, weights, due_list[d], &updated[kWidth * d], sum);
    changed.clear();
    for (std::size_t d = 0; d < due_list.size(); ++d) {
      double* w = &weights[kWidth * due_list[d]];
      if (!std::equal(w, w + kWidth, &updated[kWidth * d])) {
        std::copy_n(&updated[kWidth * d], kWidth, w);
        changed.push_back(due_list[d]);
      }
      due[due_list[d]] = 0;
    }
    ghosts_before.assign(weights.begin() + static_cast<std::ptrdiff_t>(kWidth * p.n_owned),
                         weights.end());
    halo.refresh_blocks(p, weights, kWidth);
    for (std::size_t j = p.n_owned; j < n; ++j)
      if (!std::equal(&weights[kWidth * j], &weights[kWidth * j] + kWidth,
                      &ghosts_before[kWidth * (j - p.n_owned)]))
        changed.push_back(static_cast<std::uint32_t>(j));
    for (const std::uint32_t j : changed) {
      make_due(j);
      for (std::size_t k = g.begin[j]; k < g.begin[j + 1]; ++k) make_due(g.index[k]);
    }
  }
  return weights;
}

// smooth_parts on the partners `g` of `pairs` (built once by the caller, who needs them too).
void smooth_parts_with(MPI_Comm comm, ParticleStore& p, const Partners& g,
                       const std::vector<CandidatePair>& pairs, int parts, Halo& halo,
                       std::vector<double>& part, int iterations) {
  const std::vector<double> weights = diffused_weights(p, g, pairs, halo, part, iterations);
  // Each particle joins its heaviest part. Parts heavier than 1.03 times the mean work have
  // their weights scaled down, round by round; the best balanced labelling is kept if it is no
  // worse balanced than the partition it started from.
  constexpr double kAimedImbalance = 1.03;
  std::vector<double> label(part), best_label;
  double best_imbalance = imbalance_of(doubled_work(comm, p, g, part, parts));
  std::vector<double> scale(static_cast<std::size_t>(parts), 1.0);
  for (int round = 0; round < 40; ++round) {
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      int best = static_cast<int>(part[i]);
      double most = -1;
      for (std::size_t e = 0; e < kEntries && weights[kWidth * i + 2 * e] >= 0; ++e) {
        const int q = static_cast<int>(weights[kWidth * i + 2 * e]);
        const double w = weights[kWidth * i + 2 * e + 1] * scale[static_cast<std::size_t>(q)];
        if (w > most || (w == most && q < best)) best = q, most = w;
      }
      label[i] = best;
    }
    halo.refresh_values(p, label);
    const std::vector<std::int64_t> work = doubled_work(comm, p, g, label, parts);
    const double imbalance = imbalance_of(work);
    if (imbalance <= std::max(kAimedImbalance, best_imbalance)) {
      best_label = label;
      best_imbalance = imbalance;
    }
    if (imbalance <= kAimedImbalance) break;
    double mean = 0;
    for (std::int64_t w : work) mean += static_cast<double>(w) / parts;
    for (int q = 0; q < parts; ++q)
      if (static_cast<double>(work[q]) > kAimedImbalance * mean)
        scale[q] *= 0.99 * kAimedImbalance * mean / static_cast<double>(work[q]);
  }
  if (!best_label.empty()) part.swap(best_label);
}

}  // namespace

void smooth_parts(MPI_Comm comm, ParticleStore& p, const std::vector<CandidatePair>& pairs,
                  int parts, Halo& halo, std::vector<double>& part, int iterations) {
  smooth_parts_with(comm, p, partners_of(p, pairs), pairs, parts, halo, part, iterations);
}

std::vector<int> cell_graph_destinations(MPI_Comm comm, ParticleStore& p,
                                         const std::vector<CandidatePair>& pairs,
                                         const CellGrid& grid, int parts, PartitionReport* report,
                                         Halo* halo, bool smooth) {
  // This rank's share of the coarse graph.
  std::vector<CellVertex> vertices;
  std::vector<std::int64_t> cell(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) cell[i] = grid.cell_of(p.x[i]);
  std::vector<std::int64_t> pairs_of(p.n_owned, 0);
  std::vector<CellEdge> edges;
  for (const CandidatePair& pr : pairs) {
    if (pr.a >= p.n_owned) continue;  // counted by the owner of `a`
    ++pairs_of[pr.a];
    const std::int64_t u = cell[pr.a], v = cell[pr.b];
    if (u != v) edges.push_back({std::min(u, v), std::max(u, v), 1});
  }
  for (std::size_t i = 0; i < p.n_owned; ++i) vertices.push_back({cell[i], 1, 1 + pairs_of[i]});

  // Summed per cell and per cell pair here, so that rank 0 receives about a coarse graph's
  // worth from every rank (cells shared by ranks come more than once), never one entry per
  // particle or pair. Rank 0 assembles and partitions it; every rank learns the part of every
  // non-empty cell.
  const std::vector<CellVertex> all_vertices =
      gather_to_root(comm, merged_vertices(std::move(vertices)));
  const std::vector<CellEdge> all_edges = gather_to_root(comm, merged_edges(std::move(edges)));
  std::vector<std::int64_t> cells;
  std::vector<int> part;
  std::vector<std::int64_t> summary(2 * static_cast<std::size_t>(parts) + 1,
                                    0);  // cut, owned, weight
  if (rank_of(comm) == 0) {
    CoarseGraph g = assemble(all_vertices, all_edges);
    part = partition_graph(g, parts, summary[0]);
    cells = g.cell;
    for (std::size_t v = 0; v < cells.size(); ++v) {
      summary[1 + static_cast<std::size_t>(part[v])] += g.particles[v];
      summary[1 + parts + static_cast<std::size_t>(part[v])] += g.vwgt[v];
    }
  }
  broadcast_from_root(comm, cells);
  broadcast_from_root(comm, part);
  broadcast_from_root(comm, summary);
  std::vector<int> dest(p.n_owned, 0);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const auto it = std::lower_bound(cells.begin(), cells.end(), cell[i]);
    dest[i] = part[static_cast<std::size_t>(it - cells.begin())];
  }
  if (halo != nullptr && parts > 1) {
    std::vector<double> local(p.size(), 0.0);
    for (std::size_t i = 0; i < p.n_owned; ++i) local[i] = dest[i];
    halo->refresh_values(p, local);
    const Partners g = partners_of(p, pairs);
    if (smooth) smooth_parts_with(comm, p, g, pairs, parts, *halo, local, kSmoothingIterations);
    for (std::size_t i = 0; i < p.n_owned; ++i) dest[i] = static_cast<int>(local[i]);
    // The report at the particle level: cut pairs (once, where a is owned), owned and work.
    std::fill(summary.begin(), summary.end(), 0);
    for (const CandidatePair& pr : pairs)
      if (pr.a < p.n_owned && local[pr.a] != local[pr.b]) ++summary[0];
    for (std::size_t i = 0; i < p.n_owned; ++i) ++summary[1 + static_cast<std::size_t>(dest[i])];
    global_sum_in_place(comm, summary.data(), 1 + static_cast<std::size_t>(parts));
    const std::vector<std::int64_t> work = doubled_work(comm, p, g, local, parts);
    std::copy(work.begin(), work.end(), summary.begin() + 1 + parts);
  }
  if (report) {
    report->edge_cut = summary[0];
    report->owned_per_rank.assign(summary.begin() + 1, summary.begin() + 1 + parts);
    report->imbalance = imbalance_of({summary.begin() + 1 + parts, summary.end()});
  }
  return dest;
}

PartitionPlan plan_partition(MPI_Comm comm, ParticleStore& p, std::int64_t n_global, int parts,
                             double margin, double skin, double range, double bytes_per_ghost,
                             std::int64_t particles_per_cell) {
  PartitionPlan plan;
  plan.parts = parts;
  const CellGrid grid = make_cell_grid(comm, p, n_global, parts, particles_per_cell);
  migrate_particles(comm, p, curve_destinations(comm, p, grid));
  Halo halo(comm);
  halo.build(p, range);
  const std::vector<CandidatePair> pairs = find_candidate_pairs(p, margin, skin);
  PartitionReport report;
  const std::vector<int> dest =
      cell_graph_destinations(comm, p, pairs, grid, parts, &report, &halo, particles_per_cell > 1);
  // The part of every local particle, ghosts included (from their owners).
  std::vector<double> part(p.size(), 0.0);
  for (std::size_t i = 0; i < p.n_owned; ++i) part[i] = dest[i];
  halo.refresh_values(p, part);
  // Owned particle i is a ghost of every other part that one of its partners belongs to.
  std::vector<std::vector<int>> parts_of(p.n_owned);
  for (const CandidatePair& pr : pairs) {
    const int pa = static_cast<int>(part[pr.a]), pb = static_cast<int>(part[pr.b]);
    if (pa == pb) continue;
    if (pr.a < p.n_owned) parts_of[pr.a].push_back(pb);
    if (pr.b < p.n_owned) parts_of[pr.b].push_back(pa);
  }
  std::vector<std::int64_t> ghosts(static_cast<std::size_t>(parts), 0);
  for (auto& list : parts_of) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    for (int q : list) ++ghosts[static_cast<std::size_t>(q)];
  }
  global_sum_in_place(comm, ghosts.data(), ghosts.size());
  plan.owned = report.owned_per_rank;
  plan.ghosts = ghosts;
  plan.edge_cut = report.edge_cut;
  plan.imbalance = report.imbalance;
  for (auto g : ghosts) plan.halo_bytes_per_step += static_cast<double>(g) * bytes_per_ghost;
  p.truncate_to_owned();
  return plan;
}

}  // namespace ddem

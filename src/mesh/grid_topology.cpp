#include "grid_topology.h"

#include <algorithm>
#include <bit>
#include <cstdlib>
#include <queue>
#include <utility>

#include "handrig/core/error.h"

namespace handrig::mesh_internal {
namespace {

constexpr int kCentre = 13;
constexpr uint32_t kAll = (1u << 27) - 1;

// Per position of the 3x3x3 cube: its 6- and 18-neighbours inside the cube, the centre left out.
struct CubeAdjacency {
  uint32_t n6[27], n18[27];
  uint32_t face = 0, face_edge = 0;  // N6*(centre), N18*(centre)
};

CubeAdjacency MakeAdjacency() {
  CubeAdjacency a{};
  for (int p = 0; p < 27; ++p) {
    const int px = p % 3, py = (p / 3) % 3, pz = p / 9;
    for (int q = 0; q < 27; ++q) {
      if (q == p || q == kCentre) continue;
      const int d = std::abs(q % 3 - px) + std::abs((q / 3) % 3 - py) + std::abs(q / 9 - pz);
      const int m =
          std::max({std::abs(q % 3 - px), std::abs((q / 3) % 3 - py), std::abs(q / 9 - pz)});
      if (m != 1) continue;
      if (d == 1) a.n6[p] |= 1u << q;
      if (d <= 2) a.n18[p] |= 1u << q;
    }
  }
  a.face = a.n6[kCentre];
  a.face_edge = a.n18[kCentre];
  return a;
}

const CubeAdjacency& Adjacency() {
  static const CubeAdjacency a = MakeAdjacency();
  return a;
}

// Geodesic growth: the members of `set` reached from `start` by `steps` steps of `adj`.
uint32_t Grow(uint32_t start, uint32_t set, const uint32_t* adj, int steps) {
  uint32_t g = start & set;
  for (int s = 0; s < steps; ++s) {
    uint32_t next = g;
    for (uint32_t b = g; b; b &= b - 1) next |= adj[std::countr_zero(b)] & set;
    g = next;
  }
  return g;
}

int CountComponents(uint32_t set, const uint32_t* adj) {
  int count = 0;
  while (set) {
    uint32_t component = set & (~set + 1), frontier = component;
    while (frontier) {
      uint32_t next = 0;
      for (uint32_t b = frontier; b; b &= b - 1) next |= adj[std::countr_zero(b)] & set;
      frontier = next & ~component;
      component |= next;
    }
    set &= ~component;
    ++count;
  }
  return count;
}

// Labels the components of {member} under 6- or 18-adjacency; returns the number of components.
// label: -1 for non-members.
template <typename Member>
int LabelComponents(const ValueGrid& g, bool eighteen, Member member, std::vector<int>* label) {
  label->assign(g.size(), -1);
  int count = 0;
  std::vector<size_t> stack;
  for (int k = 0; k < g.n[2]; ++k)
    for (int j = 0; j < g.n[1]; ++j)
      for (int i = 0; i < g.n[0]; ++i) {
        const size_t s = g.Index(i, j, k);
        if ((*label)[s] >= 0 || !member(s)) continue;
        (*label)[s] = count;
        stack.push_back(s);
        while (!stack.empty()) {
          const size_t c = stack.back();
          stack.pop_back();
          const int ci = static_cast<int>(c % g.n[0]), cj = static_cast<int>((c / g.n[0]) % g.n[1]),
                    ck = static_cast<int>(c / (static_cast<size_t>(g.n[0]) * g.n[1]));
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int d = std::abs(dx) + std::abs(dy) + std::abs(dz);
                if (d == 0 || d > (eighteen ? 2 : 1)) continue;
                const int x = ci + dx, y = cj + dy, z = ck + dz;
                if (x < 0 || y < 0 || z < 0 || x >= g.n[0] || y >= g.n[1] || z >= g.n[2]) continue;
                const size_t q = g.Index(x, y, z);
                if ((*label)[q] >= 0 || !member(q)) continue;
                (*label)[q] = count;
                stack.push_back(q);
              }
        }
        ++count;
      }
  return count;
}

}  // namespace

bool IsSimple6(uint32_t nb) {
  const CubeAdjacency& a = Adjacency();
  const uint32_t inside = nb & kAll & ~(1u << kCentre);
  const uint32_t outside = ~nb & kAll & ~(1u << kCentre);
  // T6+(x, X): 6-components of the order-3 geodesic 6-neighbourhood.
  const uint32_t g6 = Grow(a.face, inside, a.n6, 2);
  if (CountComponents(g6, a.n6) != 1) return false;
  // T18(x, X̄): 18-components of the order-2 geodesic 18-neighbourhood.
  const uint32_t g18 = Grow(a.face_edge, outside, a.n18, 1);
  return CountComponents(g18, a.n18) == 1;
}

TopologyStats MakeBallTopology(ValueGrid* grid, float cut_value, float fill_value) {
  HR_CHECK(cut_value > 0 && fill_value < 0);
  ValueGrid& g = *grid;
  TopologyStats stats;
  std::vector<float>& v = g.values;
  std::vector<int> label;
  // 1. The largest 6-component of the inside.
  stats.inside_components = LabelComponents(
      g, false, [&](size_t s) { return v[s] < 0; }, &label);
  if (stats.inside_components == 0) return stats;
  std::vector<size_t> sizes(stats.inside_components, 0);
  for (int l : label)
    if (l >= 0) ++sizes[l];
  const int keep = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  for (size_t s = 0; s < v.size(); ++s)
    if (label[s] >= 0 && label[s] != keep) {
      v[s] = cut_value;
      ++stats.dropped_voxels;
    }
  // 2. Cavities: 18-components of the outside that do not reach the grid's border.
  const int outside = LabelComponents(
      g, true, [&](size_t s) { return v[s] >= 0; }, &label);
  std::vector<char> open(outside, 0);
  for (int k = 0; k < g.n[2]; ++k)
    for (int j = 0; j < g.n[1]; ++j)
      for (int i = 0; i < g.n[0]; ++i) {
        if (i > 0 && j > 0 && k > 0 && i + 1 < g.n[0] && j + 1 < g.n[1] && k + 1 < g.n[2]) continue;
        const size_t s = g.Index(i, j, k);
        HR_CHECK(v[s] >= 0, "MakeBallTopology: the grid's border must be outside");
        open[label[s]] = 1;
      }
  stats.cavities = static_cast<int>(std::count(open.begin(), open.end(), 0));
  for (size_t s = 0; s < v.size(); ++s)
    if (label[s] >= 0 && !open[label[s]]) {
      v[s] = fill_value;
      ++stats.cavity_voxels;
    }
  label.clear();
  label.shrink_to_fit();

  // 3. Growth by simple voxels, deepest first, from the deepest voxel.
  enum : uint8_t { kOut = 0, kWaiting = 1, kAdded = 2 };
  constexpr uint8_t kQueued = 4, kDeferred = 8;
  std::vector<uint8_t> state(v.size(), kOut);
  size_t seed = 0;
  for (size_t s = 0; s < v.size(); ++s)
    if (v[s] < 0) {
      state[s] = kWaiting;
      if (v[s] < v[seed] || v[seed] >= 0) seed = s;
    }
  const long nx = g.n[0], nxy = static_cast<long>(g.n[0]) * g.n[1];
  long offset[27];
  for (int p = 0; p < 27; ++p) offset[p] = (p % 3 - 1) + ((p / 3) % 3 - 1) * nx + (p / 9 - 1) * nxy;
  using Entry = std::pair<float, size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  auto add = [&](size_t x) {
    state[x] = kAdded;
    for (int p = 0; p < 27; ++p) {
      if (p == kCentre) continue;
      const size_t q = x + offset[p];
      const uint8_t s = state[q];
      if ((s & 3) != kWaiting || (s & kQueued)) continue;
      const bool face = std::abs(p % 3 - 1) + std::abs((p / 3) % 3 - 1) + std::abs(p / 9 - 1) == 1;
      if (!face && !(s & kDeferred)) continue;
      state[q] = kWaiting | kQueued;
      queue.push({v[q], q});
    }
  };
  add(seed);
  while (!queue.empty()) {
    const size_t x = queue.top().second;
    queue.pop();
    if ((state[x] & 3) != kWaiting) continue;
    uint32_t nb = 0;
    for (int p = 0; p < 27; ++p)
      if ((state[x + offset[p]] & 3) == kAdded) nb |= 1u << p;
    if (IsSimple6(nb)) {
      add(x);
    } else {
      state[x] = kWaiting | kDeferred;
    }
  }
  // 4. What the growth could not add is cut.
  stats.handles_cut = LabelComponents(
      g, true, [&](size_t s) { return (state[s] & 3) == kWaiting; }, &label);
  for (size_t s = 0; s < v.size(); ++s)
    if ((state[s] & 3) == kWaiting) {
      v[s] = cut_value;
      ++stats.cut_voxels;
    }
  return stats;
}

}  // namespace handrig::mesh_internal

// Minimum s-t cut (Dinic's max-flow) for the alpha-expansion moves of the view labelling.
#include <algorithm>
#include <limits>
#include <queue>

#include "handrig/core/error.h"
#include "internal.h"

namespace handrig::texture_internal {

MinCut::MinCut(int num_nodes)
    : num_nodes_(num_nodes), source_(num_nodes), sink_(num_nodes + 1), head_(num_nodes + 2, -1) {}

void MinCut::AddArc(int from, int to, double capacity, double reverse_capacity) {
  arcs_.push_back({to, head_[from], capacity});
  head_[from] = static_cast<int>(arcs_.size()) - 1;
  arcs_.push_back({from, head_[to], reverse_capacity});
  head_[to] = static_cast<int>(arcs_.size()) - 1;
}

void MinCut::AddUnary(int node, double cost_if_source_side, double cost_if_sink_side) {
  HR_CHECK(node >= 0 && node < num_nodes_, "node index");
  const double m = std::min(cost_if_source_side, cost_if_sink_side);
  constant_ += m;
  cost_if_source_side -= m;
  cost_if_sink_side -= m;
  // A node on the sink side cuts source -> node; on the source side it cuts node -> sink.
  if (cost_if_sink_side > 0) AddArc(source_, node, cost_if_sink_side, 0);
  if (cost_if_source_side > 0) AddArc(node, sink_, cost_if_source_side, 0);
}

void MinCut::AddPairwise(int from, int to, double cost) {
  HR_CHECK(from >= 0 && from < num_nodes_ && to >= 0 && to < num_nodes_, "node index");
  HR_CHECK(cost >= 0, "a cut cost is not negative (the energy is not submodular)");
  if (cost > 0) AddArc(from, to, cost, 0);
}

bool MinCut::BuildLevels() {
  level_.assign(num_nodes_ + 2, -1);
  std::queue<int> queue;
  level_[source_] = 0;
  queue.push(source_);
  while (!queue.empty()) {
    const int u = queue.front();
    queue.pop();
    for (int a = head_[u]; a >= 0; a = arcs_[a].next)
      if (arcs_[a].residual > kEpsilon && level_[arcs_[a].to] < 0) {
        level_[arcs_[a].to] = level_[u] + 1;
        queue.push(arcs_[a].to);
      }
  }
  return level_[sink_] >= 0;
}

// One blocking-flow augmentation from u (iterative DFS along the level graph).
double MinCut::Augment() {
  double total = 0;
  std::vector<int> path;  // arcs from the source
  int u = source_;
  while (true) {
    if (u == sink_) {
      double bottleneck = std::numeric_limits<double>::infinity();
      for (int a : path) bottleneck = std::min(bottleneck, arcs_[a].residual);
      for (int a : path) {
        arcs_[a].residual -= bottleneck;
        arcs_[a ^ 1].residual += bottleneck;
      }
      total += bottleneck;
      // Restart from the tail of the first saturated arc.
      size_t keep = 0;
      while (keep < path.size() && arcs_[path[keep]].residual > kEpsilon) ++keep;
      path.resize(keep);
      u = path.empty() ? source_ : arcs_[path.back()].to;
      continue;
    }
    int& a = current_[u];
    while (a >= 0 && !(arcs_[a].residual > kEpsilon && level_[arcs_[a].to] == level_[u] + 1))
      a = arcs_[a].next;
    if (a >= 0) {
      path.push_back(a);
      u = arcs_[a].to;
      continue;
    }
    // Dead end: retreat.
    if (u == source_) break;
    level_[u] = -1;
    const int back = path.back();
    path.pop_back();
    u = arcs_[back ^ 1].to;
    current_[u] = arcs_[current_[u]].next;
  }
  return total;
}

double MinCut::Solve() {
  double flow = 0;
  while (BuildLevels()) {
    current_ = head_;
    flow += Augment();
  }
  // The source side: nodes reachable from the source in the residual graph.
  source_side_.assign(num_nodes_ + 2, false);
  std::vector<int> stack = {source_};
  source_side_[source_] = true;
  while (!stack.empty()) {
    const int u = stack.back();
    stack.pop_back();
    for (int a = head_[u]; a >= 0; a = arcs_[a].next)
      if (arcs_[a].residual > kEpsilon && !source_side_[arcs_[a].to]) {
        source_side_[arcs_[a].to] = true;
        stack.push_back(arcs_[a].to);
      }
  }
  return constant_ + flow;
}

bool MinCut::OnSinkSide(int node) const {
  HR_CHECK(!source_side_.empty(), "Solve() first");
  return !source_side_[node];
}

}  // namespace handrig::texture_internal

// Whether particles moved far enough since a reference to invalidate a list built then: the
// check behind the Verlet list's rebuilds, the walls' near lists and the contacts' near list.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "core/vec.h"
#include "particles/box.h"

namespace magbrush {

// True when some x[i] lies farther than limit_m from ref[i] (minimum image along periodic
// axes, so a wrap across a periodic face is no displacement). REQUIRES: x.size() == ref.size().
// The minimum image never lengthens a separation, so it is taken only where the raw
// displacement exceeds the limit (rare).
inline bool moved_beyond(const std::vector<Vec3>& x, const std::vector<Vec3>& ref, const Box& box,
                         double limit_m) {
  const double limit2 = limit_m * limit_m;
  const std::size_t n = x.size();
  bool moved = false;
#pragma omp parallel for schedule(static) reduction(|| : moved) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 d = x[i] - ref[i];
    if (d.squaredNorm() > limit2) {
      box.minimum_image(d);
      if (d.squaredNorm() > limit2) moved = true;
    }
  }
  return moved;
}

// The two largest of a set of values (-inf when fewer): what the exact pair test of a Verlet list
// needs (the two largest excesses D_k - a_k; see neighbors/neighbor_list.h). Exact values, so a
// parallel reduction gives the same result for any thread count.
struct TopTwo {
  double first = -std::numeric_limits<double>::infinity();
  double second = -std::numeric_limits<double>::infinity();
  void add(double e) {
    if (e > first) {
      second = first;
      first = e;
    } else if (e > second) {
      second = e;
    }
  }
  void merge(const TopTwo& o) {
    add(o.first);
    add(o.second);
  }
  double sum() const { return first + second; }
};
#pragma omp declare reduction(top_two:TopTwo \
                              : omp_out.merge(omp_in)) initializer(omp_priv = TopTwo{})

// True when every |x[i] - ref[i]| <= allowance(i) (minimum image where the raw displacement
// exceeds it). No square roots: the cheap sufficient test of a list's validity.
template <class Allowance>
bool within_allowances(const std::vector<Vec3>& x, const std::vector<Vec3>& ref, const Box& box,
                       Allowance allowance) {
  const std::size_t n = x.size();
  bool moved = false;
#pragma omp parallel for schedule(static) reduction(|| : moved) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 d = x[i] - ref[i];
    const double a = allowance(i);
    if (d.squaredNorm() > a * a) {
      box.minimum_image(d);
      if (d.squaredNorm() > a * a) moved = true;
    }
  }
  return !moved;
}

// The two largest excesses |x[i] - ref[i]| - allowance(i) (minimum image).
template <class Allowance>
TopTwo largest_excesses(const std::vector<Vec3>& x, const std::vector<Vec3>& ref, const Box& box,
                        Allowance allowance) {
  const std::size_t n = x.size();
  TopTwo top;
#pragma omp parallel for schedule(static) reduction(top_two : top) if (n >= 4096)
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 d = x[i] - ref[i];
    box.minimum_image(d);
    top.add(d.norm() - allowance(i));
  }
  return top;
}

}  // namespace magbrush

// PairLoop<Deferred>: the parallel loop over the rows of a half neighbour list, written once for
// the pair passes of the contacts (forces/particle_contacts.cc) and of the induced dipoles
// (magnetics/dipole_coupling.cc, magnetics/induced_dipole.cc).
//
// The list is CSR (offsets of n + 1 entries) and every partner j of row i is > i, as in
// NeighborList. Threads own contiguous row ranges with about equal cost (pairs plus one per
// row), each starting at a multiple of align_rows. A thread adds the contributions of its rows
// to the particles it owns directly; one to a partner owned by a later thread (a pair straddling
// a range boundary: a thin layer when the particles are in spatial order) it defers, and after
// a barrier each thread adds the deferred contributions to its own particles, from the earlier
// threads in thread order. So there are no per-thread copies of the outputs and no reduction
// pass, and a result is bit-identical for a given thread count (the order of the floating-point
// sums, and so the last bits, differs between counts).
//
// Deferred is the caller's record of one contribution; it has a member `std::uint32_t j`, the
// particle it goes to. Thread safety: run() uses internal per-thread buffers: one call at a time.
#pragma once

#include <omp.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace magbrush {

template <class Deferred>
class PairLoop {
 public:
  // Splits rows [0, n) among `threads` (>= 1), using the row starts offsets[0..n].
  void partition(const std::uint32_t* offsets, std::size_t n, int threads, std::size_t align_rows) {
    begin_.assign(static_cast<std::size_t>(threads) + 1, n);
    begin_[0] = 0;
    const double total = n > 0 ? static_cast<double>(offsets[n]) + static_cast<double>(n) : 0.0;
    std::size_t t = 1;
    for (std::size_t i = 0; i < n && t < static_cast<std::size_t>(threads); i += align_rows) {
      // Cost of rows [0, i): their pairs plus one per row.
      const double done = static_cast<double>(offsets[i]) + static_cast<double>(i);
      while (t < static_cast<std::size_t>(threads) && done >= total * t / threads) begin_[t++] = i;
    }
    deferred_.resize(static_cast<std::size_t>(threads));
  }

  // Threads of the last partition() (0 before the first).
  int threads() const { return begin_.empty() ? 0 : static_cast<int>(begin_.size()) - 1; }
  std::size_t begin(int t) const { return begin_[t]; }
  std::size_t end(int t) const { return begin_[t + 1]; }

  // On each thread t of a team of threads(): rows(t, begin(t), end(t), deferred), where rows
  // runs the pairs of those rows, writes what goes to particles below end(t) and appends the
  // rest to `deferred` (a std::vector<Deferred>&, empty at the call); then, after a barrier,
  // add(d) for every deferred d of the earlier threads whose d.j the thread owns, in thread
  // order.
  template <class Rows, class Add>
  void run(Rows&& rows, Add&& add) {
    const int threads = this->threads();
#pragma omp parallel num_threads(threads) if (threads > 1)
    {
      const int t = omp_get_thread_num();
      std::vector<Deferred>& mine = deferred_[t];
      mine.clear();
      rows(t, begin_[t], begin_[t + 1], mine);
      if (threads > 1) {
#pragma omp barrier
        const std::size_t row_start = begin_[t], row_stop = begin_[t + 1];
        for (int u = 0; u < t; ++u) {
          for (const Deferred& d : deferred_[u]) {
            if (d.j >= row_start && d.j < row_stop) add(d);
          }
        }
      }
    }
  }

 private:
  std::vector<std::size_t> begin_;  // rows [begin_[t], begin_[t + 1]) belong to thread t
  std::vector<std::vector<Deferred>> deferred_;
};

}  // namespace magbrush

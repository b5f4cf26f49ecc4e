// The far field of the carriers' dipoles: what the engine's dipole cutoff leaves out, fast
// enough to be updated during a run, and a lab-frame map of it over the cross-section.
//
// far_dipole_field_T(): at each carrier i, the field of every other carrier and every axial image
// (eq. (11), period L along z) minus the pairs the engine's near sum takes (the minimum image
// within cutoff_diameters (r_i + r_j), induced_dipole.h), as dipole_sum.h's sum over every pair
// minus its sum at the cutoff, but in O(N) per carrier:
//   - the carriers are binned into square columns of the cross-section (cell_diameters wide in x
//     and y, the whole period along z);
//   - the carriers of the columns within +-stencil_cells of carrier i's column (in x and in y)
//     are summed pair by pair: the minimum image when it is beyond the cutoff, and the axial
//     images (n != 0) from AxialImageTable;
//   - every other column as a line dipole: its summed moment M_c per period L at the column's
//     mean position X_c, B = (mu_0 / 4 pi) (2 / (L rho^2)) (2 n n - I) M_c across the line
//     (rho = x_i - X_c in the cross-section, n = rho / |rho|; a line along z of z-moments has no
//     field). A column's axial structure adds ~ exp(-2 pi rho / L) / sqrt(its carriers) and the
//     spread of its carriers about X_c ~ (cell / rho)^2 of its field: a few % of the far field
//     with the defaults (tested against dipole_sum.h);
//     the lines beyond a column's stencil are summed once per column, as a local expansion of
//     their analytic field about its centre (far_field.cc);
//   - a carrier's own images: (2 zeta(3) / L^3) diag(-1, -1, 2) m_i.
// Each stencil pair is taken once for both carriers and summed per OpenMP thread: the result is
// the same for a given number of threads.
//
// FarFieldMap (below) holds it as a lab-frame map of the cross-section. The far field as such a
// map, added to the applied field of the moment solve, gives the moments of every pair within a
// few % on the nip scene (docs/accuracy.md, "Against every pair").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec.h"
#include "magnetics/external_field.h"

namespace magbrush {

struct FarFieldOptions {
  double cutoff_diameters = 2.5;  // the near sum's cutoff (induced_dipole.h)
  double axial_period_m = 0.0;    // L > 0
  double cell_diameters = 2.0;    // columns, in diameters of the largest carrier
  int stencil_cells = 2;          // columns summed pair by pair: +-this many in x and in y
};

// The axial images of a pair, sum over n != 0 of T(d + n L e_z) (eq. (11)'s tensor; the
// images beyond n = +-1 as dipole_sum.h's tail), for |d_z| <= L/2 (the minimum image) and
// transverse distances up to rho_max, from a table: by the symmetry about the axis
//   T_images(d) = a r r^T - b I + c e_z e_z^T + e (r e_z^T + e_z r^T),  r = (d_x, d_y, 0),
// with a, b, c even in d_z and e odd, tabulated over (|r|, |d_z|) on nodes L / nodes_per_period
// apart and interpolated bilinearly. Every image is at least L/2 away, so the table is smooth:
// at 64 nodes per period it is within ~2e-3 of the images' field at the worst point (a pair
// at z = L/2) and far closer elsewhere (far_field_test).
//
// With_gradient, the table also holds the images' gradient, the symmetric rank-3 tensor
// S_abc = d_c T_images,ab (every image: +-1 and +-2 directly, the tail's by central differences),
// which by the same symmetry is
//   S = A r r r + B sym(r I) + C sym(r e_z e_z) + D sym(e_z r r) + E sym(e_z I) + F e_z e_z e_z
// (sym: the sum over the distinct orderings of the indices), A, B, C even in d_z and D, E, F
// odd. A, B, D and E are tabulated; C = -A rho^2 - 5 B and F = -D rho^2 - 5 E, from the
// tracelessness of a field that is curl- and divergence-free, so the gradient is exactly
// symmetric and traceless wherever it is read.
class AxialImageTable {
 public:
  AxialImageTable(double period_m, double rho_max_m, int nodes_per_period = 64,
                  bool with_gradient = false);
  // B at a carrier from the images of a moment m_A_m2 at separation d_m (minimum image).
  Vec3 field_T(const Vec3& d_m, const Vec3& m_A_m2) const;
  // The same B (to the bit), and the images' gradient of it, G(a, b) = dB_a / dd_b in T/m,
  // added to gradient. Needs a table built with_gradient.
  Vec3 field_T(const Vec3& d_m, const Vec3& m_A_m2, Mat3& gradient) const;
  // A pair at d_m = x_i - x_j, from one look-up: adds the field of j's images at i to b_i and of
  // i's at j to b_j (the images' tensor is even in d) and, with g_i and g_j (then g_j too, and a
  // table built with_gradient), their gradients (odd in d).
  void add_pair(const Vec3& d_m, const Vec3& m_i_A_m2, const Vec3& m_j_A_m2, Vec3& b_i_T,
                Vec3& b_j_T, Mat3* g_i_T_per_m, Mat3* g_j_T_per_m) const;

 private:
  // Per node a, b, c, e and, with the gradient, A, B, D, E after them (read together).
  std::size_t index(int ir, int iz) const {
    return (static_cast<std::size_t>(iz) * nr_ + ir) * stride_;
  }
  // The functions at d: a, b, c, e and (kGradient) A, B, D, E, the odd ones with d_z's sign.
  struct At {
    std::array<double, 4> field, gradient;
    double rho2;
  };
  template <bool kGradient>
  At at(const Vec3& d) const;
  static Vec3 field_of(const At& c, const Vec3& d, const Vec3& m);
  static Mat3 gradient_of(const At& c, const Vec3& d, const Vec3& m);
  void require_gradient() const;
  double h_;  // node spacing
  int nr_ = 0, nz_ = 0;
  std::size_t stride_ = 4;
  std::vector<double> node_;
};

// With `gradient`, also each carrier's gradient of the far field, G(a, b) = dB_a / dx_b (T/m;
// the far force is G m_i): the pairs of the stencil and their images (AxialImageTable), the line
// dipoles' gradients in the cross-section.
// Throws Error(kInvalidInput) for mismatched sizes or options out of range.
std::vector<Vec3> far_dipole_field_T(const std::vector<Vec3>& x_m,
                                     const std::vector<double>& radius_m,
                                     const std::vector<Vec3>& moment_A_m2,
                                     const FarFieldOptions& options,
                                     std::vector<Mat3>* gradient = nullptr);

// FarFieldMap: the far field held in the lab frame between updates, for a run. Cells of the
// cross-section anchored at the origin (cell (i, j) covers [i h, (i+1) h) x [j h, (j+1) h)), each
// holding the mean far field of the carriers in it, relaxed at each update:
//   value <- value + relaxation (fresh - value)   (a cell new to the map takes fresh as it is);
// cells that hold no carrier at an update are dropped. read() interpolates bilinearly between
// the centres of held cells (weights renormalised over those; zero where no held cell is near)
// the cells' values and their gradients in x and y (central differences of the interpolated map
// over half a cell at each cell's centre, taken at the update; the map is uniform along z), so
// the far force (m . grad) B of eq. (9) follows from the same map.
class FarFieldMap {
 public:
  explicit FarFieldMap(double cell_m = 1.0) : cell_(cell_m) {}
  bool empty() const { return nx_ == 0; }
  double cell_m() const { return cell_; }
  // Bins far_T[i] (at x_m[i]) into the cells and relaxes the held cells towards the cells'
  // means (relaxation 1: the means as they are).
  void update(const std::vector<Vec3>& x_m, const std::vector<Vec3>& far_T, double relaxation);
  // B and grad B of the map at p (zero where it holds nothing near p).
  FieldSample read(const Vec3& p_m) const;
  // Checkpoints: the whole map as numbers (cell, origin, size, values, held flags), and back.
  std::vector<double> save() const;
  void load(const std::vector<double>& state);

 private:
  // Calls add(cell, weight) for the held cells among the four whose centres surround (x, y),
  // with their bilinear weights; returns the weights' sum (0: none held).
  template <class F>
  double for_corners(double x, double y, F&& add) const;
  Vec3 value_at(double x, double y) const;
  void set_gradients();  // gx_, gy_ from value_ (at an update and a load)
  double cell_;
  int ix0_ = 0, iy0_ = 0, nx_ = 0, ny_ = 0;  // held cells: [ix0, ix0 + nx) x [iy0, iy0 + ny)
  std::vector<Vec3> value_, gx_, gy_;        // per cell: B, dB/dx, dB/dy
  std::vector<std::uint8_t> held_;
};

}  // namespace magbrush

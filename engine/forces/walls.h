// Walls: planes and the outside of cylinders with the axis along z (the magnet-roll sleeve and
// the development roll), moving tangentially, in contact with particles through the same
// contact law as particle pairs, with the wall as infinite mass.
//
// Effective radius: a plane gives R* = r. The outside of a cylinder of radius R touches a sphere
// of radius r with principal relative radii R' = r R / (r + R) (across the axis) and R'' = r
// (along it); the contact is elliptical and we take Hertz's equivalent radius
// R* = sqrt(R' R'') (Johnson 1985, sec. 4.2), exact for R -> infinity.
// Van der Waals attraction to a wall uses eq. (13) with d_wall -> infinity: A d_i / (12 h^2).
//
// Only the particles near a wall are tested at each step (see near_ below).
//
// Each wall accumulates the force, the torque about its axis, the number of contacts and the
// tangential (shear) forces the particles exert on it, for the nip diagnostics.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include "forces/force_model.h"
#include "forces/van_der_waals.h"

namespace magbrush {

struct PlaneWall {
  Vec3 point_m = Vec3::Zero();
  Vec3 normal = Vec3::UnitY();           // unit, pointing into the particles' side
  Vec3 velocity_m_per_s = Vec3::Zero();  // in-plane surface velocity
};

// The outside of a cylinder, axis parallel to z through (center_x_m, center_y_m).
struct CylinderWall {
  double center_x_m = 0.0;
  double center_y_m = 0.0;
  double radius_m = 0.01;
  // Surface speed, positive when the surface turns counter-clockwise seen from +z.
  double surface_speed_m_per_s = 0.0;
};

struct Wall {
  std::string name;
  std::variant<PlaneWall, CylinderWall> shape;
};

// What the particles did to one wall during the last compute().
struct WallLoad {
  Vec3 force_N = Vec3::Zero();  // total force of the particles on the wall
  double torque_z_N_m = 0.0;    // about the cylinder axis (z), or about the origin for planes
  std::int64_t contacts = 0;    // particles in contact
  double shear_sum_N = 0.0;     // sum over contacts of |F_t| (tangential contact force)
  double normal_sum_N = 0.0;    // sum over contacts of the normal contact force
  // Sum over contacts of F_t along the wall's direction of motion (cylinders: e_theta in the
  // turning sense; planes: along the wall velocity); the sign says who drags whom.
  double shear_along_motion_sum_N = 0.0;
};

template <class Law>
class WallContacts final : public ForceModel {
 public:
  WallContacts(const Law& law, const VanDerWaalsParams& vdw, std::vector<Wall> walls);

  std::string name() const override { return std::string(Law::law_name()) + "_walls"; }
  void compute(const ParticleStore& p, ForceContext& ctx) override;
  double critical_time_step(const ParticleStore& p) const override;
  StabilityReport stability() const override { return stability_; }

  // Throws kInvalidInput when a particle overlaps a wall by more than its radius (for the
  // start of a run: such a particle is on the wrong side or deep inside).
  void check_initial_overlaps(const ParticleStore& p) const;

  const std::vector<Wall>& walls() const { return walls_; }
  std::vector<Wall>& mutable_walls() { return walls_; }
  const std::vector<WallLoad>& loads() const { return loads_; }
  // Tangential springs, [wall][particle].
  std::vector<std::vector<Vec3>>& springs() { return springs_; }

 private:
  Law law_;
  VanDerWaals vdw_;
  std::vector<Wall> walls_;
  std::vector<std::vector<Vec3>> springs_;
  std::vector<WallLoad> loads_;
  StabilityReport stability_;

  // Per wall, the particles within reach plus near_skin_m_ of it at the last build: only they
  // are tested. Rebuilt when a particle has moved near_skin_m_ since then, when the
  // particle count changes or when a wall's surface moved (mutable_walls()).
  std::vector<std::vector<std::uint32_t>> near_;
  std::vector<Vec3> near_position_;
  std::vector<Wall> walls_at_build_;
  double near_skin_m_ = 0.0;
  // The lists are for these particles and these wall surfaces (displacements not checked).
  bool near_surfaces_valid(const ParticleStore& p) const;
  bool near_lists_valid(const ParticleStore& p) const;
  void build_near_lists(const ParticleStore& p);
  // Scratch of compute(), kept to avoid allocating at every step.
  std::vector<WallLoad> partial_;
  std::vector<StabilityReport> worst_;
};

}  // namespace magbrush

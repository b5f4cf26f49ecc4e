// MagnetConfig: the magnets of the nip, a magnet roll of poles and a counter magnet, as plain
// values. The job spec's `magnets` section (docs/spec.md) is read into it by jobs/job_spec.h,
// which holds each field's range; validate_magnet_config() checks how the magnets fit together.
//
// Geometry (see roll_geometry.h for the coordinates):
//   - A magnet-roll pole is a long block (uniform along z) whose axis is the radial line at
//     angle_deg; its outer face (width_m wide) is at distance outer_radius_m from the roll centre
//     and it extends height_m inwards along its axis. It is uniformly magnetised along its axis
//     with remanence remanence_T; polarity is the pole on its outer face ("N": magnetisation
//     points outwards).
//   - shape "rectangle": side faces parallel to the axis. shape "wedge": side faces on the radial
//     lines through the outer-face corners (an isosceles trapezoid narrowing inwards, like the
//     segments of an assembled magnet roll); width_m is the outer-face width for both.
//   - The counter magnet sits in the development roll at angle_deg measured at the
//     development-roll centre from the line of centres, positive downstream (past the nip in the
//     magnet sleeve's direction of motion, +y), negative upstream. Its outer face (towards the
//     development-roll surface) is depth_below_surface_m below that surface; polarity is the
//     pole on that face ("S": faces the nip). Its remanence is
//     coercivity_ratio * remanence_T(reference_pole): for ferrite B_r scales with H_c, and the
//     paper (Mio et al. 2008) gives the counter magnet as H_c,S0 / H_c,N2.
//
// Defaults (documented assumptions: the paper's J-MAG magnet design is not published; see
// docs/physics.md "Magnetic field"): seven bonded-ferrite poles B_r = 0.30 T, 4 mm radially,
// outer faces at r = 8.8 mm: N2 (main pole) 0 deg 4.5 mm wide; S1 55, N1 110, S2 165, S3 215
// (S2-S3 the same-polarity release pair), N3 265, S4 310 deg, 5 mm wide; all wedges (5 mm x 4 mm
// rectangles at these angles would overlap, e.g. N3-S4 at 45 deg apart). Counter magnet S0
// installed at 0 deg, 3 mm x 3 mm rectangle, 0.6 mm below the surface, ratio 0.45 (Fig. 3).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/error.h"
#include "magnetics/roll_geometry.h"

namespace magbrush {

enum class Polarity { kNorth, kSouth };        // spec "N" / "S": the pole on the outer face
enum class BlockShape { kRectangle, kWedge };  // spec "rectangle" / "wedge"

struct PoleConfig {
  std::string name;
  double angle_deg = 0.0;
  Polarity polarity = Polarity::kNorth;
  double width_m = 5.0e-3;
  double height_m = 4.0e-3;
  double outer_radius_m = 8.8e-3;
  double remanence_T = 0.30;
  BlockShape shape = BlockShape::kWedge;
};

struct MagnetRollConfig {
  std::vector<PoleConfig> poles;  // default_magnet_roll() when the spec gives none
};

struct CounterMagnetConfig {
  bool installed = true;
  double angle_deg = 0.0;          // theta_c
  double coercivity_ratio = 0.45;  // H_c,S0 / H_c,reference
  std::string reference_pole = "N2";
  double width_m = 3.0e-3;
  double height_m = 3.0e-3;
  double depth_below_surface_m = 6.0e-4;
  Polarity polarity = Polarity::kSouth;
  BlockShape shape = BlockShape::kRectangle;
};

struct MagnetConfig {
  MagnetRollConfig magnet_roll;
  CounterMagnetConfig counter_magnet;
  // Remanence of the counter magnet: coercivity_ratio * remanence of reference_pole.
  double counter_remanence_T() const;
};

// The seven default poles listed above.
MagnetRollConfig default_magnet_roll();
// Every default (poles and counter magnet).
MagnetConfig default_magnet_config();

// Largest remanence of a magnet: above any NdFeB grade.
inline constexpr double kMaxRemanence_T = 2.0;

// The part of a MagnetConfig a check failed on, and its member to blame ("" for the whole part).
struct MagnetFault {
  enum class Part { kPoles, kPole, kCounterMagnet };
  Part part = Part::kPoles;
  std::size_t pole = 0;  // kPole: index in magnet_roll.poles
  std::string member;    // e.g. "width_m"
};

// The Error(kInvalidInput) that validate_magnet_config() throws; fault() says where.
class MagnetConfigError : public Error {
 public:
  MagnetConfigError(MagnetFault fault, const std::string& message);
  const MagnetFault& fault() const { return fault_; }

 private:
  MagnetFault fault_;
};

// Checks how the magnets fit together (each field's own range is the spec's, jobs/job_spec.h):
// at least one pole, unique pole names, an existing reference pole when the counter magnet is
// installed and its remanence at most kMaxRemanence_T, every magnet inside its roll (a pole's
// outer face at most at the sleeve radius, height_m < outer_radius_m so that no block crosses
// its roll centre, the counter magnet no deeper than the development-roll radius allows, no
// corner beyond the sleeve / development-roll radius) and no two magnets overlapping.
void validate_magnet_config(const MagnetConfig& config, const RollGeometry& geometry);

}  // namespace magbrush

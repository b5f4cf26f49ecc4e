#include "scene/nip_scene.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "core/error.h"
#include "core/phase_timer.h"
#include "core/units.h"
#include "core/vec_array.h"
#include "forces/gravity.h"
#include "particles/spatial_sort.h"
#include "scene/scene_builder.h"

namespace magbrush {
namespace {

constexpr double kDeg = kPi / 180.0;

Vec3 polar(double r, double theta_deg, double z) {
  return Vec3(r * std::cos(theta_deg * kDeg), r * std::sin(theta_deg * kDeg), z);
}

// Carrier diameters: all diameter_m, or log-normal with geometric std sigma_g truncated at
// d50 sigma_g^(+-k) (inverse-CDF sampling of a truncated normal in log d by rejection).
std::vector<double> draw_diameters(const CarrierSpec& c, std::mt19937_64& rng) {
  std::vector<double> d(static_cast<std::size_t>(c.count), c.diameter_m);
  if (c.diameter_geometric_std <= 1.0) return d;
  const double s = std::log(c.diameter_geometric_std);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (auto& x : d) {
    double u;
    do u = normal(rng);
    while (std::abs(u) > c.diameter_truncation_sigmas);
    x = c.diameter_m * std::exp(s * u);
  }
  return d;
}

}  // namespace

double NipScene::angle_deg(const Vec3& x) { return std::atan2(x.y(), x.x()) / kDeg; }

NipScene::NipScene(const JobSpec& spec)
    : spec_(spec),
      rolls_(spec.geometry.roll_geometry()),
      v_sleeve_(spec.motion.magnet_sleeve_speed_m_per_s),
      rng_(static_cast<std::uint64_t>(spec.run.seed)) {
  const auto& g = spec_.geometry;
  const auto& c = spec_.carriers;
  const double d_max = c.max_diameter_m();
  // Carriers farther than this from the sleeve have left the brush: they re-enter upstream.
  outer_radius_m_ = rolls_.magnet_roll_radius_m +
                    std::max({2.0e-3, 4.0 * spec_.supply.layer_thickness_m, 20.0 * d_max});

  // The box: the sector's bounding rectangle (5 deg and 0.5 mm of slack), periodic in z.
  Box box;
  double x_lo = 1e9, x_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
  for (double r : {rolls_.magnet_roll_radius_m - d_max, outer_radius_m_}) {
    for (double a = g.sector_start_deg - 5.0; a <= g.sector_end_deg + 5.0 + 1e-9; a += 0.5) {
      const Vec3 x = polar(r, a, 0.0);
      x_lo = std::min(x_lo, x.x());
      x_hi = std::max(x_hi, x.x());
      y_lo = std::min(y_lo, x.y());
      y_hi = std::max(y_hi, x.y());
    }
  }
  box.lo = Vec3(x_lo - 5e-4, y_lo - 5e-4, 0.0);
  box.hi = Vec3(x_hi + 5e-4, y_hi + 5e-4, g.axial_length_m);
  box.periodic = {false, false, true};

  SimulationSettings s;
  s.dt_s = spec_.run.dt_s;
  s.threads = static_cast<int>(spec_.run.threads);
  s.stability.check_every = spec_.run.monitor_every;
  s.stability.max_overlap_ratio = spec_.run.max_overlap_ratio;
  s.stability.max_interval_s = spec_.outputs.observables_interval_s;  // every row is checked
  s.enforce_critical_time_step = spec_.run.stability_check == StabilityCheck::kRefuse;
  s.dt_pointer = "/run/dt_s";
  s.refusal_override_hint = "or set /run/stability_check to \"monitor\" to run past the estimate";
  sim_ = std::make_unique<Simulation>(ParticleStore{}, box, s);
  fill();

  VoigtMaterial material;
  material.young_modulus_Pa = c.young_modulus_Pa;
  material.poisson_ratio = c.poisson_ratio;
  material.friction = c.friction_coefficient;
  material.damping_ratio = c.damping_ratio;
  material.tangential_damping = spec_.run.tangential_damping;
  VanDerWaalsParams vdw;
  vdw.hamaker_J = c.hamaker_J;
  vdw.min_gap_m = c.vdw_min_separation_m;
  vdw.cutoff_gap_m = c.vdw_cutoff_separation_m;
  vdw.enabled = c.hamaker_J > 0.0;
  const VoigtContact law(material);
  contacts_ =
      &sim_->add(std::make_unique<ParticleContacts<VoigtContact>>(law, vdw, contact_skin_m(c)));
  const double v_dev = spec_.motion.development_roll_speed_m_per_s;
  std::vector<Wall> walls(2);
  walls[kMagnetSleeveWall] = {"magnet_sleeve",
                              CylinderWall{0.0, 0.0, rolls_.magnet_roll_radius_m, v_sleeve_}};
  // Counter-rotating rolls: the development-roll surface at the nip (its -x side) moves along
  // +y like the sleeve, which for a roll centred at +x is a clockwise turn.
  walls[kDevelopmentRollWall] = {
      "development_roll",
      CylinderWall{rolls_.development_roll_centre_m().x(), 0.0, rolls_.development_roll_radius_m,
                   spec_.motion.counter_rotating ? -v_dev : v_dev}};
  walls_ = &sim_->add(std::make_unique<WallContacts<VoigtContact>>(law, vdw, walls));
  walls_->check_initial_overlaps(sim_->particles());
  if (spec_.dipoles.relative_permeability > 1.0) {
    auto field = spec_sector_field(spec_, outer_radius_m_ - rolls_.magnet_roll_radius_m);
    dipoles_ = &sim_->add(std::make_unique<InducedDipoleModel>(field, spec_.dipoles));
    // /dipoles/far_update_factor: near = the nip window plus the margin.
    dipoles_->set_near_region(spec_.outputs.nip_half_angle_deg + spec_.dipoles.far_margin_deg);
  }
  sim_->add(std::make_unique<Gravity>(Vec3(0.0, -9.81, 0.0)));
  sim_->setup();
  reorder_every_ = std::max<std::int64_t>(1, std::llround(kReorderInterval_s / s.dt_s));
}

void NipScene::fill() {
  const auto& g = spec_.geometry;
  const auto& c = spec_.carriers;
  const double phi = spec_.supply.solid_fraction;
  std::vector<double> diam = draw_diameters(c, rng_);
  const double d_max = c.max_diameter_m();
  // A simple cubic arrangement of spacing a fills the fraction (pi/6) (d/a)^3 = phi.
  const double a = std::max(d_max * 1.02, c.diameter_m * std::cbrt(kPi / (6.0 * phi)));
  const double sector_deg = g.sector_end_deg - g.sector_start_deg;
  const int nz = std::max(1, static_cast<int>(std::floor(g.axial_length_m / a)));
  ParticleStore& p = sim_->particles();
  p.reserve(diam.size());
  std::uniform_real_distribution<double> jitter(-0.01 * a, 0.01 * a);
  std::size_t placed = 0;
  for (int layer = 0; placed < diam.size(); ++layer) {
    const double r = rolls_.magnet_roll_radius_m + 0.5 * d_max * 1.01 + layer * a;
    if (r > outer_radius_m_ - a) {
      throw Error(Code::kInvalidInput,
                  std::to_string(c.count) +
                      " carriers do not fit in the sector: " + std::to_string(placed) +
                      " placed in layers up to " + std::to_string(r - rolls_.magnet_roll_radius_m) +
                      " m above the sleeve; reduce /carriers/count or widen the sector",
                  Where{.pointer = "/carriers/count"});
    }
    const int n_theta = static_cast<int>(std::floor(sector_deg * kDeg * r / a));
    std::vector<int> sites(static_cast<std::size_t>(n_theta) * nz);
    std::iota(sites.begin(), sites.end(), 0);
    std::shuffle(sites.begin(), sites.end(), rng_);  // a partial last layer spreads evenly
    for (int site : sites) {
      if (placed == diam.size()) break;
      const double theta = g.sector_start_deg + (site / nz + 0.5) * sector_deg / n_theta;
      const double z = (site % nz + 0.5) * g.axial_length_m / nz;
      Vec3 x = polar(r + std::abs(jitter(rng_)), theta, z + jitter(rng_));
      sim_->box().wrap(x);
      const std::size_t i = p.add(x, 0.5 * diam[placed], c.density_kg_m3);
      p.velocity[i] = v_sleeve_ * Vec3(-std::sin(theta * kDeg), std::cos(theta * kDeg), 0.0);
      ++placed;
    }
  }
}

// Places carrier i at a free spot of the entering layer: within /supply/layer_thickness_m of
// the sleeve, clear of every other carrier and of the development roll. The spot is searched
// in the first `width` degrees of the sector, then in windows twice, four times... as wide (up
// to a quarter of the sector), then above the layer up to the development roll. A carrier that
// finds no spot waits (see recycle()).
NipScene::Placement NipScene::place_in_supply(std::size_t i) {
  ParticleStore& p = sim_->particles();
  const auto& g = spec_.geometry;
  const double r_i = p.radius[i];
  const double r0 = rolls_.magnet_roll_radius_m;
  const double h = std::max(spec_.supply.layer_thickness_m, 4.0 * r_i);
  const double width_deg = std::max(1.0, 6.0 * r_i / r0 / kDeg);
  const double sector_deg = g.sector_end_deg - g.sector_start_deg;
  const double widest_deg = std::max(width_deg, 0.25 * sector_deg);
  const Vec3 dev_centre = rolls_.development_roll_centre_m();
  const double dev_clear = rolls_.development_roll_radius_m + 1.01 * r_i;
  // The carriers in the widest window (plus a margin), to test candidate spots against; their
  // angles as recycle() keeps them (angle_deg of the current positions).
  std::vector<std::size_t> zone;
  const double zone_end_deg = g.sector_start_deg + widest_deg + 4.0 * r_i / r0 / kDeg;
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (k != i && angle_deg_[k] < zone_end_deg) zone.push_back(k);
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Box& box = sim_->box();
  auto free_at = [&](const Vec3& x) {
    if (std::hypot(x.x() - dev_centre.x(), x.y() - dev_centre.y()) < dev_clear) return false;
    for (std::size_t k : zone) {
      Vec3 d = x - p.position[k];
      box.minimum_image(d);
      const double reach = r_i + p.radius[k];
      if (d.squaredNorm() < reach * reach) return false;
    }
    return true;
  };
  auto search = [&](double w_deg, double r_lo, double r_hi, Vec3& x) {
    for (int attempt = 0; attempt < 100; ++attempt) {
      const double r = r_lo + u(rng_) * (r_hi - r_lo);
      x = polar(r, g.sector_start_deg + u(rng_) * w_deg, u(rng_) * g.axial_length_m);
      box.wrap(x);
      if (free_at(x)) return true;
    }
    return false;
  };
  Vec3 x;
  Placement where = Placement::kWaiting;
  const double r_lo = r0 + 1.01 * r_i;
  for (double w = width_deg; where == Placement::kWaiting; w *= 2.0) {
    if (search(std::min(w, widest_deg), r_lo, r0 + h - r_i, x)) where = Placement::kLayer;
    if (w >= widest_deg) break;
  }
  if (where == Placement::kWaiting) {
    // The layer is full: above it, up to the outer radius (free_at keeps the spot clear of the
    // development roll).
    if (search(width_deg, r0 + h - r_i, outer_radius_m_ - 2.0 * r_i, x))
      where = Placement::kAboveLayer;
  }
  if (where == Placement::kWaiting) return where;
  const double theta = angle_deg(x) * kDeg;
  p.position[i] = x;
  p.velocity[i] = v_sleeve_ * Vec3(-std::sin(theta), std::cos(theta), 0.0);
  p.angular_velocity[i].setZero();
  for (auto& s : walls_->springs()) {
    if (i < s.size()) s[i].setZero();
  }
  return where;
}

bool NipScene::outside_sector(const Vec3& x, double angle) const {
  const auto& g = spec_.geometry;
  return angle > g.sector_end_deg || angle < g.sector_start_deg - 1.0 ||
         std::hypot(x.x(), x.y()) > outer_radius_m_;
}

void NipScene::recycle() {
  PhaseScope timed(Phase::kRecycle);
  ParticleStore& p = sim_->particles();
  const std::size_t n = p.size();
  // Every carrier's angle and whether it left, in parallel (the placements below move only the
  // carriers they place, so these stay the values the serial scan would see; a placed carrier's
  // angle is updated after its placement, for the zones of the next ones).
  angle_deg_.resize(n);
  leaving_.resize(n);
  const Vec3* x = p.position.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    angle_deg_[i] = angle_deg(x[i]);
    leaving_[i] = outside_sector(x[i], angle_deg_[i]) ? 1 : 0;
  }
  std::size_t waiting = 0;
  const std::int64_t recycled_before = recycled_;
  for (std::size_t i = 0; i < n; ++i) {
    if (!leaving_[i]) continue;
    const Placement where = place_in_supply(i);
    angle_deg_[i] = angle_deg(p.position[i]);
    if (where == Placement::kWaiting) {
      // No free spot upstream: the carrier waits in the supply (the developer sump behind the
      // doctor blade). It stays where it left, at rest, and is placed at a later recycle.
      p.velocity[i].setZero();
      p.angular_velocity[i].setZero();
      ++waiting;
      continue;
    }
    ++recycled_;
    if (where == Placement::kAboveLayer) ++placed_above_layer_;
  }
  max_waiting_ = std::max(max_waiting_, static_cast<std::int64_t>(waiting));
  // Held dipole forces (/dipoles/force_interval_steps) are updated after carriers moved.
  if (dipoles_ && recycled_ != recycled_before) dipoles_->positions_changed();
}

void NipScene::step() {
  sim_->step();
  // The reorder goes first: its checkpoint must hold the springs of the contacts as the step's
  // forces left them; a carrier recycled in this step still holds springs of its old contacts
  // (zeroed at the next force pass), which a checkpoint cannot place at its new position.
  if (reorder_every_ > 0 && sim_->step_index() % reorder_every_ == 0) reorder();
  if (spec_.supply.recycle && sim_->step_index() % recycle_every_ == 0) recycle();
}

void NipScene::reorder() {
  PhaseScope timed(Phase::kReorder);
  // Through the scene's checkpoint: everything a resumed run needs is in it, so the run goes on
  // as it would from the checkpoint, only in the new order.
  Checkpoint c = checkpoint();
  const std::vector<std::uint32_t> order =
      sort_spatially(sim_->particles(), sim_->box(), 2.0 * spec_.carriers.max_diameter_m());
  reorder_checkpoint(c, order);
  restore(c);
  ++reorders_;
}

void reorder_checkpoint(Checkpoint& c, const std::vector<std::uint32_t>& order) {
  const std::size_t n = c.position_m.size();
  if (order.size() != n) throw Error(Code::kInternal, "reorder_checkpoint: permutation size");
  std::vector<std::int64_t> new_index(n);
  for (std::size_t k = 0; k < n; ++k) new_index[order[k]] = static_cast<std::int64_t>(k);
  auto permute = [&](auto& v, std::size_t width) {
    if (v.size() != n * width) return;
    const auto old = v;
    for (std::size_t k = 0; k < n; ++k) {
      for (std::size_t w = 0; w < width; ++w) v[width * k + w] = old[width * order[k] + w];
    }
  };
  permute(c.id, 1);
  permute(c.position_m, 1);
  permute(c.velocity_m_per_s, 1);
  permute(c.angular_velocity_rad_per_s, 1);
  permute(c.radius_m, 1);
  for (const char* key : {"force", "torque", "induced_dipole.moments", "induced_dipole.y",
                          "induced_dipole.y_previous"}) {
    if (auto it = c.extra.find(key); it != c.extra.end()) permute(it->second, 3);
  }
  if (auto it = c.extra.find("induced_dipole.moment_ids"); it != c.extra.end()) {
    permute(it->second, 1);
  }
  // Contact pairs (i < j, spring xi of i relative to j; swapped: -xi) and walls (j < 0).
  for (std::size_t k = 0; k < c.contact_tangential_m.size(); ++k) {
    std::int64_t& i = c.contact_pairs[2 * k];
    std::int64_t& j = c.contact_pairs[2 * k + 1];
    i = new_index[static_cast<std::size_t>(i)];
    if (j < 0) continue;
    j = new_index[static_cast<std::size_t>(j)];
    if (i > j) {
      std::swap(i, j);
      c.contact_tangential_m[k] = -c.contact_tangential_m[k];
    }
  }
}

NipObservation NipScene::observe() const {
  NipObservation o;
  const ParticleStore& p = sim_->particles();
  const double half = spec_.outputs.nip_half_angle_deg;
  for (const Vec3& x : p.position) {
    if (std::abs(angle_deg(x)) <= half) o.carriers_in_nip += 1.0;
  }
  const WallLoad& dev = walls_->loads()[kDevelopmentRollWall];
  o.dev_contacts = static_cast<double>(dev.contacts);
  o.dev_shear_sum_N = dev.shear_sum_N;
  o.dev_shear_along_motion_sum_N = dev.shear_along_motion_sum_N;
  o.dev_torque_N_m = dev.torque_z_N_m;
  return o;
}

std::vector<double> profile_bin_centres_deg(const JobSpec& spec) {
  const auto& g = spec.geometry;
  const auto n = static_cast<std::size_t>(spec.outputs.angle_bins);
  std::vector<double> c(n);
  const double w = (g.sector_end_deg - g.sector_start_deg) / static_cast<double>(n);
  for (std::size_t k = 0; k < n; ++k) c[k] = g.sector_start_deg + (k + 0.5) * w;
  return c;
}

std::vector<double> NipScene::bin_centres_deg() const { return profile_bin_centres_deg(spec_); }

namespace {
template <class F>
void for_each_bin(const JobSpec& spec, const ParticleStore& p, F&& f) {
  const auto& g = spec.geometry;
  const auto n = spec.outputs.angle_bins;
  const double w = (g.sector_end_deg - g.sector_start_deg) / static_cast<double>(n);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto bin = static_cast<std::int64_t>(
        std::floor((NipScene::angle_deg(p.position[i]) - g.sector_start_deg) / w));
    if (bin >= 0 && bin < n) f(static_cast<std::size_t>(bin), i);
  }
}
}  // namespace

std::vector<double> NipScene::speed_profile() const {
  const auto n = static_cast<std::size_t>(spec_.outputs.angle_bins);
  std::vector<double> sum(n, 0.0), count(n, 0.0);
  const ParticleStore& p = sim_->particles();
  for_each_bin(spec_, p, [&](std::size_t b, std::size_t i) {
    sum[b] += p.velocity[i].norm() / v_sleeve_;
    count[b] += 1.0;
  });
  for (std::size_t b = 0; b < n; ++b) sum[b] = count[b] > 0 ? sum[b] / count[b] : std::nan("");
  return sum;
}

std::vector<double> NipScene::height_profile_m() const {
  const auto n = static_cast<std::size_t>(spec_.outputs.angle_bins);
  std::vector<double> h(n, 0.0);
  const ParticleStore& p = sim_->particles();
  const double r0 = rolls_.magnet_roll_radius_m;
  for_each_bin(spec_, p, [&](std::size_t b, std::size_t i) {
    const double top = std::hypot(p.position[i].x(), p.position[i].y()) + p.radius[i] - r0;
    h[b] = std::max(h[b], top);
  });
  return h;
}

Checkpoint NipScene::checkpoint() {
  const ParticleStore& p = sim_->particles();
  Checkpoint c;
  c.step = sim_->step_index() + 1;
  c.time_s = sim_->time_s();
  c.id = p.id;
  c.position_m = p.position;
  c.velocity_m_per_s = p.velocity;
  c.angular_velocity_rad_per_s = p.angular_velocity;
  c.radius_m = p.radius;
  // Particle pairs (i < j) and wall contacts (i, -1 - wall) with tangential history.
  const NeighborList& list = contacts_->neighbor_list();
  const std::vector<Vec3>& springs = contacts_->springs();
  for (std::size_t i = 0; i + 1 < list.offsets().size(); ++i) {
    for (std::uint32_t s = list.offsets()[i]; s < list.offsets()[i + 1]; ++s) {
      if (s < springs.size() && springs[s] != Vec3::Zero()) {
        c.contact_pairs.push_back(static_cast<std::int64_t>(i));
        c.contact_pairs.push_back(static_cast<std::int64_t>(list.neighbors()[s]));
        c.contact_tangential_m.push_back(springs[s]);
      }
    }
  }
  const auto& wall_springs = walls_->springs();
  for (std::size_t w = 0; w < wall_springs.size(); ++w) {
    for (std::size_t i = 0; i < wall_springs[w].size(); ++i) {
      if (wall_springs[w][i] == Vec3::Zero()) continue;
      c.contact_pairs.push_back(static_cast<std::int64_t>(i));
      c.contact_pairs.push_back(-1 - static_cast<std::int64_t>(w));
      c.contact_tangential_m.push_back(wall_springs[w][i]);
    }
  }
  std::ostringstream rng;
  rng << rng_;
  c.rng_state = rng.str();
  c.extra["force"] = flatten(p.force);
  c.extra["torque"] = flatten(p.torque);
  c.extra["scene_counters"] = {static_cast<double>(recycled_),
                               static_cast<double>(placed_above_layer_),
                               static_cast<double>(max_waiting_)};
  if (dipoles_) {
    dipoles_->save_state(c.extra);
    dipoles_->invalidate_neighbors();
  }
  contacts_->mutable_neighbor_list().invalidate();
  return c;
}

void NipScene::restore(const Checkpoint& c) {
  ParticleStore& p = sim_->particles();
  const std::size_t n = p.size();
  if (c.position_m.size() != n || c.radius_m != p.radius) {
    throw Error(Code::kIo,
                "the checkpoint holds " + std::to_string(c.position_m.size()) +
                    " carriers with other radii than this scene's " + std::to_string(n) +
                    ": it was written for another spec",
                Where{.model = "checkpoint"});
  }
  p.id = c.id;
  p.position = c.position_m;
  p.velocity = c.velocity_m_per_s;
  p.angular_velocity = c.angular_velocity_rad_per_s;
  p.force = unflatten(state_at(c.extra, "force"));
  p.torque = unflatten(state_at(c.extra, "torque"));
  if (p.force.size() != n || p.torque.size() != n) {
    throw Error(Code::kIo, "checkpoint force/torque arrays have the wrong size",
                Where{.model = "checkpoint"});
  }
  sim_->set_clock(c.step - 1, c.time_s);
  restore_springs(c);
  std::istringstream rng(c.rng_state);
  rng >> rng_;
  const std::vector<double>& counters = state_at(c.extra, "scene_counters");
  if (counters.size() == 3) {
    recycled_ = static_cast<std::int64_t>(counters[0]);
    placed_above_layer_ = static_cast<std::int64_t>(counters[1]);
    max_waiting_ = static_cast<std::int64_t>(counters[2]);
  }
  if (dipoles_) dipoles_->load_state(c.extra);
}

void NipScene::start_from(const Checkpoint& c, double perturbation_relative) {
  ParticleStore& p = sim_->particles();
  const std::size_t n = p.size();
  if (c.position_m.size() != n || c.radius_m.size() != n || c.velocity_m_per_s.size() != n ||
      c.angular_velocity_rad_per_s.size() != n || c.id.size() != n) {
    throw Error(Code::kInvalidInput,
                "the initial state holds " + std::to_string(c.position_m.size()) +
                    " carriers, this spec " + std::to_string(n) +
                    ": a run starts only from a state of the same carriers",
                Where{.pointer = "/carriers/count"});
  }
  const double density = spec_.carriers.density_kg_m3;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = c.radius_m[i];
    const double m = density * 4.0 / 3.0 * kPi * r * r * r;  // as ParticleStore::add
    p.radius[i] = r;
    p.mass[i] = m;
    p.inertia[i] = 0.4 * m * r * r;
    p.inv_mass[i] = 1.0 / m;
    p.inv_inertia[i] = 1.0 / p.inertia[i];
  }
  p.id = c.id;
  p.position = c.position_m;
  p.velocity = c.velocity_m_per_s;
  p.angular_velocity = c.angular_velocity_rad_per_s;
  if (perturbation_relative > 0.0) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (Vec3& v : p.velocity) {
      for (int k = 0; k < 3; ++k) v[k] *= 1.0 + perturbation_relative * u(rng_);
    }
  }
  const double dt = sim_->dt_s();
  const std::int64_t step = std::llround(c.time_s / dt);
  sim_->set_clock(step, static_cast<double>(step) * dt);
  restore_springs(c);
  recycled_ = placed_above_layer_ = max_waiting_ = 0;
  if (dipoles_) dipoles_->invalidate_neighbors();
  sim_->recompute_forces();
}

void NipScene::restore_springs(const Checkpoint& c) {
  ParticleStore& p = sim_->particles();
  const std::size_t n = p.size();
  // Tangential springs: a list at the restored positions holds every pair in contact.
  NeighborList& list = contacts_->mutable_neighbor_list();
  list.build(p, sim_->box());
  std::vector<Vec3> springs(list.num_pairs(), Vec3::Zero());
  auto& wall_springs = walls_->springs();
  for (auto& w : wall_springs) w.assign(n, Vec3::Zero());
  for (std::size_t k = 0; k < c.contact_tangential_m.size(); ++k) {
    const std::int64_t i = c.contact_pairs[2 * k], j = c.contact_pairs[2 * k + 1];
    if (i < 0 || static_cast<std::size_t>(i) >= n) continue;
    if (j < 0) {
      const auto w = static_cast<std::size_t>(-1 - j);
      if (w < wall_springs.size()) wall_springs[w][i] = c.contact_tangential_m[k];
      continue;
    }
    const auto* row = list.neighbors().data();
    const std::uint32_t lo = list.offsets()[i], hi = list.offsets()[i + 1];
    const auto* it = std::lower_bound(row + lo, row + hi, static_cast<std::uint32_t>(j));
    if (it == row + hi || *it != static_cast<std::uint32_t>(j)) {
      // A carrier recycled at the checkpoint's step still holds the springs of the contacts it
      // left (the next force pass zeroes them: a tangential spring lives while its pair overlaps);
      // its old partners are far now, and the spring goes as it would in the run.
      Vec3 d = p.position[static_cast<std::size_t>(j)] - p.position[static_cast<std::size_t>(i)];
      sim_->box().minimum_image(d);
      if (d.norm() >
          p.radius[static_cast<std::size_t>(i)] + p.radius[static_cast<std::size_t>(j)]) {
        continue;
      }
      throw Error(Code::kIo,
                  "checkpoint contact " + std::to_string(i) + "-" + std::to_string(j) +
                      " is not a neighbour pair at the stored positions",
                  Where{.model = "checkpoint"});
    }
    springs[static_cast<std::size_t>(it - row)] = c.contact_tangential_m[k];
  }
  contacts_->set_springs(springs);
  list.invalidate();
}

void NipScene::store_moments() {
  ParticleStore& p = sim_->particles();
  if (dipoles_ && dipoles_->moments().size() == p.size()) {
    p.magnetic_moment = dipoles_->moments();
  }
}

}  // namespace magbrush

// Velocity Verlet for translation and rotation of spheres (a two-step method):
//   1. kick_drift: v += (dt/2) F/m, omega += (dt/2) T/I, x += dt v   (then forces are recomputed,
//      starting from F = m a for a uniform body acceleration a such as gravity, T = 0)
//   2. kick:       v += (dt/2) F/m, omega += (dt/2) T/I
// Why this integrator: second order, symplectic for conservative forces (bounded energy drift,
// tested over 1e5 steps), one force evaluation per step, exact for free fall, and the scheme
// the peer DEM codes use, so the benchmark compares like with like. Velocity-dependent forces
// (dashpots) see the half-step velocity. Spheres need no orientation: only omega is integrated
// (paper eq. (2)); eq. (1) for v.
#pragma once

#include "particles/box.h"
#include "particles/particle_store.h"

namespace magbrush {

// Half kick with the current forces, then drift; wraps positions along periodic axes. Then
// sets force = m a and torque = 0, the start of the next force evaluation (in the same pass
// over the particles, instead of a clearing pass and a gravity pass). With
// previous_kick_pending, the previous step's closing half kick (which uses the same forces) is
// done first in the same pass: the same operations in the same order as kick() followed by
// kick_drift(), so the same bits, with one pass over the particles fewer.
void kick_drift(ParticleStore& p, const Box& box, double dt_s, const Vec3& body_accel_m_per_s2,
                bool previous_kick_pending = false);
// Half kick with the current forces.
void kick(ParticleStore& p, double dt_s);

}  // namespace magbrush

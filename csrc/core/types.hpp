// Particle kinds and small shared types.
#pragma once
#include <cstdint>

namespace wcmps {

// Particle kinds. Static kinds (WALL, GHOST) are stored first in the arrays and never
// reordered; dynamic kinds (FLUID, INFLOW, OUTFLOW) follow; STORED particles (the
// open-boundary reservoir, no physical values) sit beyond the active range. INFLOW and
// OUTFLOW particles move with a velocity of their own (nothing accelerates them); an
// OUTFLOW particle's pressure is imposed (the hydrostatic pressure under an outlet level).
enum class Kind : std::int8_t { Fluid = 0, Wall = 1, Ghost = 2, Inflow = 3, Stored = 4, Outflow = 5 };

inline constexpr std::int8_t kind_code(Kind k) noexcept { return static_cast<std::int8_t>(k); }

// FLUID, INFLOW and OUTFLOW: the kinds that are water (as neighbours).
inline constexpr bool is_water(std::int8_t k) noexcept {
    return k == kind_code(Kind::Fluid) || k == kind_code(Kind::Inflow) || k == kind_code(Kind::Outflow);
}

enum class PressureGradient : int {
    Standard = 0,   // (p_j - p_i)
    Min = 1,        // (p_j - min_k p_k), Koshizuka & Oka 1996
    Symmetric = 2,  // (p_j + p_i), momentum conserving
};

enum class Status : int {
    Ok = 0,
    NonFinite = 1,         // NaN or inf in position or velocity
    VelocityBound = 2,     // |u| above the bound derived from the scene
    LeftDomain = 3,        // a particle left the scene's bounding box
    NeighborOverflow = 4,  // too many neighbours: particles clustered (number density collapse)
    StoreEmpty = 5,        // open boundary ran out of stored particles
    MaxSteps = 6,          // stopped by the step budget (not an error)
    TimeStalled = 7,       // dt below the float resolution of t: a step would not move the clock
};

}  // namespace wcmps

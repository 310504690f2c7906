// Solver configuration: plain data, validated at the Python boundary (wcmps.params).
#pragma once
#include <cmath>
#include <stdexcept>
#include <string>

#include "types.hpp"

namespace wcmps {

struct Config {
    double l0 = 0.01;            // initial particle spacing [m]
    double re_ratio = 3.1;       // re / l0
    double rho = 1000.0;         // reference density [kg/m3]
    double c0 = 20.0;            // artificial sound speed [m/s]
    double gamma = 7.0;          // Tait exponent
    double beta = 0.97;          // free-surface threshold n* < beta n0
    double courant = 0.2;        // C in dt = C l0 / (c0 + u_max)
    double viscosity = 1e-6;     // laminar kinematic viscosity [m2/s]
    double smagorinsky_cs = 0.0; // Cs; 0 switches the turbulence pass off
    double shifting = 0.0;       // particle-shifting coefficient kappa: dr = -kappa l0^2 grad n / n0 (0 = off)
    double artificial_viscosity = 0.0; // alpha: adds nu_art = alpha c0 l0 to the viscous pass
    double bulk_viscosity = 0.0; // alpha_b: a bulk viscosity zeta = alpha_b c0 l0 on div u (corrector)
    double wall_contact = 0.0;   // d_c / l0 of the wall contact of free-surface particles (0 = off)
    double static_weight = 1.0;  // weight of a wall or ghost particle in the pair sums: (l0_wall / l0)^2,
                                 // 1/4 for walls refined to l0/2 (SolverParams.wall_refinement)
    double wall_roughness = 0.0; // k_s: sand roughness of the walls for the log-law wall friction [m] (0 = off)
    double gx = 0.0, gy = -9.81; // gravity [m/s2]
    double gravity_ramp = 0.0;   // ramp time of gravity (smooth start) [s]; 0 = none
    double dt_max = 1e30;        // upper bound on dt [s]
    double fixed_dt = 0.0;       // >0: use this dt regardless of the CFL limit (testing)
    bool clip_negative_pressure = true;
    bool free_slip = false;
    bool wall_pressure_extrapolated = true;  // wall p from nearby fluid + hydrostatic term (else EOS)
    bool wall_pressure_dynamic = false;      // extrapolation carries the fluid's own acceleration, g - a_j (curved walls)
    double wall_pressure_floor = 0.0;        // lowest extrapolated wall / ghost pressure [Pa] (< 0: wall suction)
    PressureGradient gradient = PressureGradient::Min;
    double skin_ratio = 0.3;     // neighbour-list skin / l0
    double velocity_bound = 1e30;// divergence guard |u| bound [m/s]
    double xmin = -1e30, xmax = 1e30, ymin = -1e30, ymax = 1e30;  // domain box
    int guard_interval = 50;     // steps between last-good-state snapshots
    int reorder_interval = 1;    // reorder fluid by cell every k-th neighbour rebuild (restarts are bitwise only for 1: the rebuild counter is not checkpointed)
};

// The core's own floor under the checks of wcmps.params (which give the user's messages):
// a Config set by hand through the raw bindings must not hang (a huge re/l0 makes the
// lattice sums loop (2m+1)^2 times), divide by zero or run time backwards.
inline void check_config(const Config& c) {
    auto refuse = [](const std::string& what) { throw std::invalid_argument("Config: " + what); };
    if (!(std::isfinite(c.l0) && c.l0 > 0.0)) refuse("l0 must be finite and > 0");
    if (!(c.re_ratio > 1.0 && c.re_ratio <= 8.0)) refuse("re_ratio must be in (1, 8]");
    if (!(c.skin_ratio >= 0.0 && c.skin_ratio <= 8.0)) refuse("skin_ratio must be in [0, 8]");
    if (!(std::isfinite(c.c0) && c.c0 > 0.0)) refuse("c0 must be finite and > 0");
    if (!(std::isfinite(c.fixed_dt) && c.fixed_dt >= 0.0)) refuse("fixed_dt must be finite and >= 0 (0: off)");
    if (c.fixed_dt == 0.0 && !(c.courant > 0.0 && c.courant <= 1.0)) refuse("courant must be in (0, 1]");
    if (!(c.dt_max > 0.0)) refuse("dt_max must be > 0");
    if (!(c.static_weight > 0.0 && c.static_weight <= 1.0)) refuse("static_weight must be in (0, 1]");
    if (c.wall_roughness > 0.0 && c.static_weight < 1.0)  // the wall function reads wall particles l0 apart
        refuse("wall_roughness needs walls at the fluid spacing (static_weight 1)");
    const int g = static_cast<int>(c.gradient);
    if (g < static_cast<int>(PressureGradient::Standard) || g > static_cast<int>(PressureGradient::Symmetric))
        refuse("gradient is not a PressureGradient");
    if (c.guard_interval < 0 || c.reorder_interval < 1) refuse("guard_interval must be >= 0, reorder_interval >= 1");
}

}  // namespace wcmps

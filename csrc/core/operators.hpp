// MPS particle operators (Koshizuka & Oka 1996; Shakibaeinia & Jin 2010), d = 2:
//   number density  n_i        = sum_j W(r_ij)
//   gradient        <grad f>_i = (d/n0) sum_j (f_j - f_i) (r_j - r_i) / r_ij^2 W(r_ij)
//   Laplacian       <lap f>_i  = (2d/(lambda n0)) sum_j (f_j - f_i) W(r_ij)
// Each function fills rows i in [0, n) for which want(i) holds, iterating over the
// neighbour list (which may contain pairs beyond re: the skin; W = 0 there).
//
// The water flag of a neighbour j (FLUID, INFLOW, OUTFLOW) comes to the number-density and
// viscous loops as a 32-bit int (`water[j]`, filled by the solver from kind once per pass),
// not as the int8 kind: there the vectorised int8 gather was measured 2.1x slower per row once
// the particles had left their lattice (number-density pass with the divergence, 5k dam break
// at T = 0.5: 129 -> 61 ns per row). The corrector's bulk term keeps the int8 kind (an int32
// copy measured no faster there); its near-surface flags are scattered, not gathered
// (near_surface_flags below).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "kernel.hpp"
#include "neighbors.hpp"
#include "parallel.hpp"
#include "types.hpp"

namespace wcmps {

inline constexpr double kDim = 2.0;
using PairTerm = float;  // storage of the cached pair term W / r^2

// Number density n_i = sum_j W(r_ij) for rows i in [first, n) with want(i), and the pair
// term a_ij = W(r_ij) / r_ij^2 of every neighbour-list entry into pair_a (indexed like the
// list: pair_a[nl.offset(i) + k]), which the pressure gradient at the same positions reuses
// (pressure_acceleration). With a non-null live, also live[i] = 1 + the last k with W > 0
// (0 for none): the later loops at the same positions stop there, since the entries after
// it contribute exactly nothing. Rows are ordered by distance level (NeighborList), so that
// cut drops most of the skin: on the resting lattice at re/l0 = 2.1, 12 of 20 entries are
// within re.
// With Grad, also the gradient (gn)_i = sum -W'(r_ij) (r_j - r_i) / r_ij,
// -W'(r) = 3 (1 - r/re)^2 / re (for particle shifting), in the same loop.
//
// With a static weight sw != 1 (refined walls: wall and ghost particles at l0 / m, each
// standing for (1/m)^2 of a fluid particle's area), every pair term with a static
// neighbour j < n_static is multiplied by sw: the number density, the pair term a_ij (so
// the pressure gradient too) and the shifting gradient. With sw == 1 the loop is the
// unweighted one (a separate instantiation: the same arithmetic, bitwise).
//
// With a non-null div (Div), also the velocity divergence between water particles,
//   (div u)_i = (d/n0) sum_{j water} (u_j - u_i).(r_j - r_i) W / r^2,
// for the bulk viscosity of the corrector (pressure_acceleration), in the same loop.
struct DivergenceInput {
    const double* u;
    const double* v;
    const std::int32_t* water;  // 1 for water particles (see the note at the top)
    double n0;
    double* out;
};

template <bool Grad, bool Div = false, bool Weighted = false, class Want>
void number_density_pass(int nt, const NeighborList& nl, const double* x, const double* y, std::size_t first,
                         std::size_t n, double re, double* out, double* gnx, double* gny, PairTerm* pair_a,
                         std::int32_t* live, double reach, Want want, const DivergenceInput* div = nullptr,
                         std::size_t n_static = 0, double sw = 1.0) {
    const long long nn = static_cast<long long>(n);
    const std::int32_t ns32 = static_cast<std::int32_t>(n_static);
    const double inv_re = 1.0 / re;
    const double r_floor = 1e-12 * re;  // coincident particles: a finite pair term
    WCMPS_OMP_FOR(nt)
    for (long long ii = static_cast<long long>(first); ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) continue;
        const std::int32_t* row = nl.row(i);
        PairTerm* pa = pair_a + nl.offset(i);
        const int cnt = nl.prefix(i, reach);  // the entries after it are beyond re
        const double xi = x[i], yi = y[i];
        double ui = 0.0, vi = 0.0;
        if constexpr (Div) {
            ui = div->u[i];
            vi = div->v[i];
        }
        double s = 0.0, gx = 0.0, gy = 0.0, dv = 0.0;
        int last = 0;
        WCMPS_SIMD(reduction(+ : s, gx, gy, dv) reduction(max : last))
        for (int k = 0; k < cnt; ++k) {
            const std::int32_t j = row[k];
            const double dx = x[j] - xi, dy = y[j] - yi;
            const double r = std::sqrt(dx * dx + dy * dy);
            const double q = std::max(0.0, 1.0 - r * inv_re);
            double wj = 1.0;  // the neighbour's weight
            if constexpr (Weighted) wj = j < ns32 ? sw : 1.0;
            const double w = q * q * q;
            s += Weighted ? wj * w : w;
            last = std::max(last, w > 0.0 ? k + 1 : 0);
            const double inv_r = 1.0 / std::max(r, r_floor);  // the pass's one division
            const double a = w * inv_r * inv_r;  // unweighted: the divergence's (water pairs only)
            pa[k] = static_cast<PairTerm>(Weighted ? wj * a : a);
            if constexpr (Grad) {
                const double g = (Weighted ? wj * 3.0 : 3.0) * q * q * inv_re * inv_r;
                gx += g * dx;
                gy += g * dy;
            }
            if constexpr (Div) {
                const double f = div->water[j] != 0 ? a : 0.0;
                dv += f * ((div->u[j] - ui) * dx + (div->v[j] - vi) * dy);
            }
        }
        out[i] = s;
        if (live != nullptr) live[i] = last;
        if constexpr (Div) div->out[i] = kDim / div->n0 * dv;
        if constexpr (Grad) {
            gnx[i] = gx;
            gny[i] = gy;
        }
    }
}

// The pass with its extras chosen at run time: the shifting gradient when gnx and gny are
// given, the divergence when div is (the one place that picks an instantiation).
template <class Want>
void number_density_with(int nt, const NeighborList& nl, const double* x, const double* y, std::size_t first,
                         std::size_t n, double re, double* out, double* gnx, double* gny, PairTerm* pair_a,
                         std::int32_t* live, double reach, Want want, const DivergenceInput* div,
                         std::size_t n_static = 0, double sw = 1.0) {
    const bool grad = gnx != nullptr && gny != nullptr;
    if (sw != 1.0) {
        if (grad && div)
            number_density_pass<true, true, true>(nt, nl, x, y, first, n, re, out, gnx, gny, pair_a, live, reach, want,
                                                  div, n_static, sw);
        else if (grad)
            number_density_pass<true, false, true>(nt, nl, x, y, first, n, re, out, gnx, gny, pair_a, live, reach, want,
                                                   nullptr, n_static, sw);
        else if (div)
            number_density_pass<false, true, true>(nt, nl, x, y, first, n, re, out, nullptr, nullptr, pair_a, live, reach,
                                                   want, div, n_static, sw);
        else
            number_density_pass<false, false, true>(nt, nl, x, y, first, n, re, out, nullptr, nullptr, pair_a, live, reach,
                                                    want, nullptr, n_static, sw);
        return;
    }
    if (grad && div)
        number_density_pass<true, true>(nt, nl, x, y, first, n, re, out, gnx, gny, pair_a, live, reach, want, div);
    else if (grad)
        number_density_pass<true>(nt, nl, x, y, first, n, re, out, gnx, gny, pair_a, live, reach, want);
    else if (div)
        number_density_pass<false, true>(nt, nl, x, y, first, n, re, out, nullptr, nullptr, pair_a, live, reach, want, div);
    else
        number_density_pass<false>(nt, nl, x, y, first, n, re, out, nullptr, nullptr, pair_a, live, reach, want);
}

template <class Want>
void number_density(int nt, const NeighborList& nl, const double* x, const double* y, std::size_t first,
                    std::size_t n, double re, double* out, PairTerm* pair_a, std::int32_t* live, Want want) {
    number_density_pass<false>(nt, nl, x, y, first, n, re, out, nullptr, nullptr, pair_a, live,
                               std::numeric_limits<double>::infinity(), want);
}

template <class Want>
void gradient(int nt, const NeighborList& nl, const double* x, const double* y, const double* f,
              std::size_t n, double re, double n0, double* gx, double* gy, Want want) {
    const long long nn = static_cast<long long>(n);
    const double c = kDim / n0;
    const double r2_floor = 1e-24 * re * re;  // (1e-12 re)^2, as number_density_pass floors r
    WCMPS_OMP_FOR(nt)
    for (long long ii = 0; ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) continue;
        const std::int32_t* row = nl.row(i);
        const int cnt = nl.count(i);
        double sx = 0.0, sy = 0.0;
        for (int k = 0; k < cnt; ++k) {
            const std::int32_t j = row[k];
            const double dx = x[j] - x[i], dy = y[j] - y[i];
            const double r2 = dx * dx + dy * dy;
            const double w = kernel_weight(std::sqrt(r2), re);
            if (w == 0.0) continue;
            const double a = (f[j] - f[i]) * w / std::max(r2, r2_floor);  // coincident points: finite
            sx += a * dx;
            sy += a * dy;
        }
        gx[i] = c * sx;
        gy[i] = c * sy;
    }
}

template <class Want>
void laplacian(int nt, const NeighborList& nl, const double* x, const double* y, const double* f,
               std::size_t n, double re, double n0, double lambda, double* out, Want want) {
    const long long nn = static_cast<long long>(n);
    const double c = 2.0 * kDim / (lambda * n0);
    WCMPS_OMP_FOR(nt)
    for (long long ii = 0; ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) continue;
        const std::int32_t* row = nl.row(i);
        const int cnt = nl.count(i);
        double s = 0.0;
        for (int k = 0; k < cnt; ++k) {
            const std::int32_t j = row[k];
            const double dx = x[j] - x[i], dy = y[j] - y[i];
            s += (f[j] - f[i]) * kernel_weight(std::sqrt(dx * dx + dy * dy), re);
        }
        out[i] = c * s;
    }
}

// Pressure gradient divided by density, for the variants of types.hpp.
// Writes (ax, ay) = -(1/rho) grad p for rows i in [first, n) with want(i):
//   -(d/(n0 rho)) sum_j (p_j - p_ref) W / r^2 (r_j - r_i),
// p_ref = p_i (standard), min(p_i, p_j within re) (Koshizuka's min form: every pair term
// is exactly >= 0, the force only pushes apart) or -p_i (symmetric). The pair terms
// W / r^2 come from pair_a, filled by number_density_pass at the same positions (the
// pressure pass and the corrector see the same x*): no square root or kernel here. The
// min comes from a first loop over the same entries (W > 0: within re); both loops are
// branch-free and vectorised (pairs in the skin have W = 0 and drop out); with live (from
// number_density_pass) they stop after the row's last entry within re. (Fusing the two
// as sum p_j a dx - pmin sum a dx was measured: no gain.)
//
// With divu != nullptr, the pair term carries a bulk (volume) viscosity: p_j - p_ref becomes
// p_j - p_ref - bulk ((div u)_j + (div u)_i) for water neighbours j, bulk = rho zeta, i.e.
// -(1/rho) grad(p - rho zeta div u): it damps compressive (acoustic) motion and leaves a
// divergence-free shear flow alone (divu from number_density_pass at the same x*, u*).
template <class Want>
void pressure_acceleration(int nt, const NeighborList& nl, const double* x, const double* y,
                           const double* p, const PairTerm* pair_a, const std::int32_t* live, std::size_t first,
                           std::size_t n, double n0,
                           double rho, PressureGradient variant, double* ax, double* ay, Want want,
                           const double* divu = nullptr, double bulk = 0.0, const std::int8_t* kind = nullptr) {
    const long long nn = static_cast<long long>(n);
    const double c = -kDim / (n0 * rho);
    const double inf = std::numeric_limits<double>::infinity();
    const bool want_min = variant == PressureGradient::Min;
    WCMPS_OMP_FOR(nt)
    for (long long ii = static_cast<long long>(first); ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) continue;
        const std::int32_t* row = nl.row(i);
        const PairTerm* pa = pair_a + nl.offset(i);
        const int cnt = live != nullptr ? live[i] : nl.count(i);  // entries past live[i]: W = 0
        const double xi = x[i], yi = y[i], pi = p[i];
        double pref = variant == PressureGradient::Symmetric ? -pi : pi;
        if (want_min) {
            double pmin = pi;
            WCMPS_SIMD(reduction(min : pmin))
            for (int k = 0; k < cnt; ++k) {
                const std::int32_t j = row[k];
                // an unconditional gather and an additive mask (+inf beyond re): as fast
                // just released as in a developed flow (a masked gather was not)
                pmin = std::min(pmin, p[j] + (pa[k] > PairTerm(0) ? 0.0 : inf));
            }
            pref = pmin;
        }
        double sx = 0.0, sy = 0.0;
        if (divu == nullptr) {
            WCMPS_SIMD(reduction(+ : sx, sy))
            for (int k = 0; k < cnt; ++k) {
                const std::int32_t j = row[k];
                const double a = (p[j] - pref) * pa[k];
                sx += a * (x[j] - xi);
                sy += a * (y[j] - yi);
            }
        } else {
            // bulk viscosity: p - rho zeta div u in the pair term, water neighbours only, in
            // the symmetric (sum) form: the negative adjoint of the divergence above, so the
            // term only takes energy out (sum_i u_i . a_i = -zeta sum_i (div u)_i^2 < 0);
            // the difference form is not, and it drove the still tank unstable
            const double di = divu[i];
            WCMPS_SIMD(reduction(+ : sx, sy))
            for (int k = 0; k < cnt; ++k) {
                const std::int32_t j = row[k];
                const double dd = is_water(kind[j]) ? divu[j] + di : 0.0;
                const double a = (p[j] - pref - bulk * dd) * pa[k];
                sx += a * (x[j] - xi);
                sy += a * (y[j] - yi);
            }
        }
        ax[i] = c * sx;
        ay[i] = c * sy;
    }
}

// Near-surface flags for particle shifting: near[i] = 1 when particle i is on the free
// surface or has a free-surface particle within re (W > 0), for i in [0, n). Scattered from
// the surface particles' own rows, which holds the same set: the list is symmetric (both
// rows of a pair come from the same build positions) and so is the pair term at the same
// positions (r_ij = r_ji bitwise); ghosts have no rows but carry no surface flag either (the
// EOS skips them). This reads the surface flags once per particle instead of once per pair:
// the vectorised int8 gather in the corrector's min loop cost 19 -> 54 ns per row once the
// particles had left their lattice (5k dam break at T = 0.5, standalone loop). Serial, so
// the same for any thread count (an OR); a few percent of the particles are on the surface.
inline void near_surface_flags(const NeighborList& nl, const PairTerm* pair_a, const std::int32_t* live,
                               const std::int8_t* surface, std::size_t n, std::int8_t* near) {
    for (std::size_t i = 0; i < n; ++i) near[i] = surface[i] != 0 ? 1 : 0;
    for (std::size_t s = 0; s < n; ++s) {
        if (surface[s] == 0) continue;
        const std::int32_t* row = nl.row(s);
        const PairTerm* pa = pair_a + nl.offset(s);
        const int cnt = live != nullptr ? live[s] : nl.count(s);
        for (int k = 0; k < cnt; ++k)
            if (pa[k] > PairTerm(0)) near[row[k]] = 1;
    }
}

// Eddy viscosity nu_t = (Cs l0)^2 sqrt(2 S:S) with the strain rate from the MPS velocity
// gradient (Gotoh et al. 2001 sub-particle-scale model). Rows in [first, n) with want(i).
// water_only (may be null: every neighbour) limits the gradient to neighbours j with
// water_only[j] != 0: with free-slip walls, whose particles rest at u = 0 but do not hold
// the fluid back, as viscous_acceleration leaves them out of its sum.
template <class Want>
void smagorinsky_viscosity(int nt, const NeighborList& nl, const double* x, const double* y,
                           const double* u, const double* v, std::size_t first, std::size_t n, double re, double n0,
                           double cs_l0_sq, double* nut, Want want,
                           double reach = std::numeric_limits<double>::infinity(),
                           const std::int32_t* water_only = nullptr, std::size_t n_static = 0, double sw = 1.0) {
    const long long nn = static_cast<long long>(n);
    const double c = kDim / n0;
    const double r2_floor = 1e-24 * re * re;  // (1e-12 re)^2, as number_density_pass floors r
    WCMPS_OMP_FOR(nt)
    for (long long ii = static_cast<long long>(first); ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) {
            nut[i] = 0.0;
            continue;
        }
        const std::int32_t* row = nl.row(i);
        const int cnt = nl.prefix(i, reach);  // the entries after it are beyond re
        double uxx = 0, uxy = 0, vxx = 0, vxy = 0;  // du/dx, du/dy, dv/dx, dv/dy
        for (int k = 0; k < cnt; ++k) {
            const std::int32_t j = row[k];
            if (water_only != nullptr && water_only[j] == 0) continue;
            const double dx = x[j] - x[i], dy = y[j] - y[i];
            const double r2 = dx * dx + dy * dy;
            const double w = kernel_weight(std::sqrt(r2), re);
            if (w == 0.0) continue;
            const double a = (static_cast<std::size_t>(j) < n_static ? sw : 1.0) * w /
                             std::max(r2, r2_floor);  // coincident particles: a finite term
            const double du = (u[j] - u[i]) * a, dv = (v[j] - v[i]) * a;
            uxx += du * dx;
            uxy += du * dy;
            vxx += dv * dx;
            vxy += dv * dy;
        }
        uxx *= c; uxy *= c; vxx *= c; vxy *= c;
        const double sxy = 0.5 * (uxy + vxx);
        const double ss = uxx * uxx + vxy * vxy + 2.0 * sxy * sxy;  // S:S
        nut[i] = cs_l0_sq * std::sqrt(2.0 * ss);
    }
}

// Whether viscous_acceleration reads the water flags: not in its default case (no-slip
// walls, no numerical viscosity, no eddy viscosity), where every pair has one viscosity.
inline bool viscous_reads_water(bool eddy, bool no_slip, double nu_art) noexcept {
    return eddy || !no_slip || nu_art != 0.0;
}

// Viscous acceleration div(nu_eff grad u) by the MPS Laplacian:
//   a_i = c [ sum_{j in wall_set} nu_ij (u_j - u_i) W + nu_art sum_{j fluid} (u_j - u_i) W ],
// with the pair viscosity nu_ij = nu + (nu_t,i + nu_t,j)/2 (nut may be null: laminar),
// wall_set = every neighbour (no-slip walls) or the fluid ones (free-slip walls), and the
// numerical viscosity nu_art acting between fluid particles only: it damps acoustic noise
// in the fluid but adds no wall friction. water[j] != 0: FLUID, INFLOW, OUTFLOW.
template <class Want>
void viscous_acceleration(int nt, const NeighborList& nl, const double* x, const double* y,
                          const double* u, const double* v, const double* nut, const std::int32_t* water,
                          std::size_t first, std::size_t n, double re, double n0, double lambda, double nu,
                          double nu_art, bool no_slip, double* ax, double* ay, Want want,
                          double reach = std::numeric_limits<double>::infinity(), std::size_t n_static = 0,
                          double sw = 1.0) {
    const std::int32_t ns32 = static_cast<std::int32_t>(n_static);
    const long long nn = static_cast<long long>(n);
    const double c = 2.0 * kDim / (lambda * n0);
    const double inv_re = 1.0 / re;
    WCMPS_OMP_FOR(nt)
    for (long long ii = static_cast<long long>(first); ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) continue;
        const std::int32_t* row = nl.row(i);
        const int cnt = nl.prefix(i, reach);  // the entries after it are beyond re
        const double xi = x[i], yi = y[i], ui = u[i], vi = v[i];
        double ax_all = 0.0, ay_all = 0.0, ax_f = 0.0, ay_f = 0.0;
        if (!viscous_reads_water(nut != nullptr, no_slip, nu_art)) {
            // one viscosity for every pair (the default: no-slip walls, no numerical
            // viscosity): no fluid-only sum, no flag lookup
            if (sw == 1.0) {
                WCMPS_SIMD(reduction(+ : ax_all, ay_all))
                for (int k = 0; k < cnt; ++k) {
                    const std::int32_t j = row[k];
                    const double dx = x[j] - xi, dy = y[j] - yi;
                    const double w = kernel_weight_fast(std::sqrt(dx * dx + dy * dy), inv_re);
                    ax_all += (u[j] - ui) * w;
                    ay_all += (v[j] - vi) * w;
                }
            } else {  // refined walls: static neighbours weighted by sw
                WCMPS_SIMD(reduction(+ : ax_all, ay_all))
                for (int k = 0; k < cnt; ++k) {
                    const std::int32_t j = row[k];
                    const double dx = x[j] - xi, dy = y[j] - yi;
                    const double w = (j < ns32 ? sw : 1.0) * kernel_weight_fast(std::sqrt(dx * dx + dy * dy), inv_re);
                    ax_all += (u[j] - ui) * w;
                    ay_all += (v[j] - vi) * w;
                }
            }
            ax_all *= nu;
            ay_all *= nu;
        } else if (nut == nullptr) {
            WCMPS_SIMD(reduction(+ : ax_all, ay_all, ax_f, ay_f))
            for (int k = 0; k < cnt; ++k) {
                const std::int32_t j = row[k];
                const double dx = x[j] - xi, dy = y[j] - yi;
                const double w = (j < ns32 ? sw : 1.0) * kernel_weight_fast(std::sqrt(dx * dx + dy * dy), inv_re);
                const double du = (u[j] - ui) * w, dv = (v[j] - vi) * w;
                const double f = water[j] != 0 ? 1.0 : 0.0;
                ax_all += du;
                ay_all += dv;
                ax_f += f * du;
                ay_f += f * dv;
            }
            const double nw = no_slip ? nu : 0.0, nf = no_slip ? nu_art : nu + nu_art;
            ax_all = nw * ax_all + nf * ax_f;
            ay_all = nw * ay_all + nf * ay_f;
        } else {
            const double nuti = nut[i];
            for (int k = 0; k < cnt; ++k) {
                const std::int32_t j = row[k];
                const bool fl = water[j] != 0;
                if (!no_slip && !fl) continue;
                const double dx = x[j] - xi, dy = y[j] - yi;
                const double w = (j < ns32 ? sw : 1.0) * kernel_weight_fast(std::sqrt(dx * dx + dy * dy), inv_re);
                const double nuij = nu + 0.5 * (nuti + nut[j]) + (fl ? nu_art : 0.0);
                ax_all += nuij * (u[j] - ui) * w;
                ay_all += nuij * (v[j] - vi) * w;
            }
        }
        ax[i] = c * ax_all;
        ay[i] = c * ay_all;
    }
}

// Rough-wall friction: a log-law wall function for walls of sand roughness k_s. Laminar
// shear at no-slip wall particles, nu (u_j - u_i) / l0^2, is what a resolved viscous layer
// would give; at hydraulic scales (l0 of centimetres to decimetres, turbulent flow over
// concrete) it is negligible against the real wall stress, and a chute comes out almost
// frictionless. Here a fluid particle i in the wall's first layer (at a distance y from the
// wall surface) feels the fully rough law of the wall, U_t / u* = ln(30 y / k_s) / kappa
// (Nikuradse; kappa = 0.41; the logarithm floored at kLogFloor where the roughness reaches the
// particle), as the stress rho u*^2 over the wall length l0 it covers:
//   a_i = -(u*^2 / l0) U_t / |U_t|,  u* = kappa |U_t| / ln(30 y / k_s),
// U_t the velocity tangent to the wall (walls do not move). The wall normal e is the
// kernel-weighted sum of the unit vectors from the wall particles within re to i, normalised
// (exact for a straight wall wherever i sits along it); d = (r_i - r_w).e for the nearest
// wall particle w, and y = d - l0/2 is the distance to the wall surface, which lies half a
// spacing in front of the wall particles (where Scene puts them): the first layer is
// d < kWallLayer l0 (its particles sit at d = l0, y = l0/2; the next row at d = 2 l0).
// Added to (ax, ay) for rows [first, n) with want(i). The relaxation time of the term,
// l0 ln^2 / (kappa^2 |U_t|) >= 24 l0 / |U_t|, is over a hundred CFL steps (C l0 / (c0 + u)),
// so the explicit update cannot reverse the flow.
inline constexpr double kKarman = 0.41;
inline constexpr double kWallLayer = 1.5;
inline constexpr double kLogFloor = 2.0;

template <class Want>
void wall_friction(int nt, const NeighborList& nl, const double* x, const double* y, const double* u,
                   const double* v, const std::int8_t* kind, std::size_t wall_end, std::size_t first,
                   std::size_t n, double re, double l0, double ks, double* ax, double* ay, Want want,
                   double reach = std::numeric_limits<double>::infinity()) {
    const long long nn = static_cast<long long>(n);
    const double inv_re = 1.0 / re;
    const double dmax = kWallLayer * l0;
    const double k2 = kKarman * kKarman;
    const std::int32_t wend = static_cast<std::int32_t>(wall_end);
    WCMPS_OMP_FOR(nt)
    for (long long ii = static_cast<long long>(first); ii < nn; ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        if (!want(i)) continue;
        const std::int32_t* row = nl.row(i);
        const int cnt = nl.prefix(i, reach);
        const double xi = x[i], yi = y[i];
        double ex = 0.0, ey = 0.0, best = std::numeric_limits<double>::infinity();
        std::int32_t jb = -1;
        for (int k = 0; k < cnt; ++k) {
            const std::int32_t j = row[k];
            if (j >= wend || kind[j] != kind_code(Kind::Wall)) continue;
            const double dx = xi - x[j], dy = yi - y[j];
            const double r2 = dx * dx + dy * dy;
            const double r = std::sqrt(r2);
            const double w = kernel_weight_fast(r, inv_re);
            if (w == 0.0 || r == 0.0) continue;
            ex += w * dx / r;
            ey += w * dy / r;
            if (r2 < best) { best = r2; jb = j; }
        }
        const double en = std::sqrt(ex * ex + ey * ey);
        if (jb < 0 || !(en > 0.0)) continue;
        ex /= en;
        ey /= en;
        const double dist = (xi - x[jb]) * ex + (yi - y[jb]) * ey;
        if (!(dist > 0.0 && dist < dmax)) continue;
        const double yw = dist - 0.5 * l0;  // to the wall surface
        const double un = u[i] * ex + v[i] * ey;
        const double utx = u[i] - un * ex, uty = v[i] - un * ey;
        const double ut = std::sqrt(utx * utx + uty * uty);
        if (!(ut > 0.0)) continue;
        const double lg = yw > 0.0 ? std::max(kLogFloor, std::log(30.0 * yw / ks)) : kLogFloor;
        const double f = k2 * ut / (lg * lg * l0);  // u*^2 / (l0 |U_t|)
        ax[i] -= f * utx;
        ay[i] -= f * uty;
    }
}

}  // namespace wcmps

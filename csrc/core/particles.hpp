// Structure-of-arrays particle store with a fixed capacity.
//
// Index ranges: [0, n_static) walls and ghosts (never reordered), [n_static, n_active)
// fluid and inflow particles (reordered by cell for locality), [n_active, capacity) the
// store of inactive particles used by open boundaries. All storage is allocated by
// allocate(); nothing here allocates afterwards.
#pragma once
#include <cstdint>
#include <vector>

#include "types.hpp"

namespace wcmps {

struct Particles {
    std::vector<double> x, y, u, v, p, n;
    std::vector<double> xb, yb;    // positions at the last neighbour-list build
    std::vector<double> nut;       // eddy viscosity (sized only when turbulence is on)
    std::vector<double> ax, ay;    // per-step acceleration scratch
    std::vector<double> gnx, gny;  // number-density gradient at x* (sized only when shifting is on)
    std::vector<std::int8_t> near_surface;  // a free-surface particle within re (shifting only)
    std::vector<double> accx, accy;  // fluid acceleration of the last step (dynamic wall pressure only)
    std::vector<double> gvx, gvy;    // this step's gravity + viscous acceleration (dynamic wall pressure only)
    std::vector<double> divu;      // velocity divergence at x*, u* (sized only with a bulk viscosity)
    std::vector<std::int8_t> kind, surface;
    std::vector<std::int32_t> id;      // stable particle id (input order)
    std::vector<std::int32_t> wall_of; // ghost -> index of its wall particle (static range)
    std::size_t n_static = 0, n_active = 0, capacity = 0;

    void allocate(std::size_t cap, bool turbulence, bool shifting, bool bulk, bool dynamic_wall) {
        capacity = cap;
        for (auto* a : {&x, &y, &u, &v, &p, &n, &xb, &yb, &ax, &ay}) a->assign(cap, 0.0);
        nut.assign(turbulence ? cap : 0, 0.0);
        gnx.assign(shifting ? cap : 0, 0.0);
        gny.assign(shifting ? cap : 0, 0.0);
        near_surface.assign(shifting ? cap : 0, 0);
        divu.assign(bulk ? cap : 0, 0.0);
        for (auto* a : {&accx, &accy, &gvx, &gvy}) a->assign(dynamic_wall ? cap : 0, 0.0);
        kind.assign(cap, kind_code(Kind::Stored));
        surface.assign(cap, 0);
        id.assign(cap, -1);
        wall_of.assign(cap, -1);
    }

    bool is(std::size_t i, Kind k) const noexcept { return kind[i] == kind_code(k); }
};

// The subset of a Particles store that defines the physical state (for the last-good-state
// backup and checkpoints).
struct StateBackup {
    std::vector<double> x, y, u, v, p, n, xb, yb;
    std::vector<std::int8_t> kind, surface;
    std::vector<std::int32_t> id;
    std::size_t n_active = 0;
    double t = 0.0, dt = 0.0;
    long long step = 0;
    bool list_dirty = false;  // the neighbour list is due for a full rebuild
    bool valid = false;

    void allocate(std::size_t cap) {
        for (auto* a : {&x, &y, &u, &v, &p, &n, &xb, &yb}) a->assign(cap, 0.0);
        kind.assign(cap, 0);
        surface.assign(cap, 0);
        id.assign(cap, 0);
    }
};

}  // namespace wcmps

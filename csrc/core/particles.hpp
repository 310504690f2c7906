// Structure-of-arrays particle store with a fixed capacity.
//
// Index ranges: [0, n_static) walls and ghosts (never reordered), [n_static, n_active)
// fluid and inflow particles (reordered by cell for locality), [n_active, capacity) the
// store of inactive particles used by open boundaries. All storage is allocated by
// allocate(); nothing here allocates afterwards.
#pragma once
#include <algorithm>
#include <cstdint>
#include <type_traits>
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

    // Every per-particle array, and whether it is sized under the given options: the one
    // list that allocate() sizes and slot_bytes() counts.
    template <class F>
    void for_each_array(bool turbulence, bool shifting, bool bulk, bool dynamic_wall, F&& f) {
        for (auto* a : {&x, &y, &u, &v, &p, &n, &xb, &yb, &ax, &ay}) f(*a, true);
        f(nut, turbulence);
        f(gnx, shifting);
        f(gny, shifting);
        f(near_surface, shifting);
        f(divu, bulk);
        for (auto* a : {&accx, &accy, &gvx, &gvy}) f(*a, dynamic_wall);
        f(kind, true);
        f(surface, true);
        f(id, true);
        f(wall_of, true);
    }

    void allocate(std::size_t cap, bool turbulence, bool shifting, bool bulk, bool dynamic_wall) {
        capacity = cap;
        for_each_array(turbulence, shifting, bulk, dynamic_wall, [cap](auto& a, bool sized) {
            a.assign(sized ? cap : 0, typename std::decay_t<decltype(a)>::value_type{});
        });
        std::fill(kind.begin(), kind.end(), kind_code(Kind::Stored));
        std::fill(id.begin(), id.end(), -1);
        std::fill(wall_of.begin(), wall_of.end(), -1);
    }

    // Bytes allocate() takes per capacity slot under the given options.
    static std::size_t slot_bytes(bool turbulence, bool shifting, bool bulk, bool dynamic_wall) {
        Particles none;
        std::size_t b = 0;
        none.for_each_array(turbulence, shifting, bulk, dynamic_wall, [&b](auto& a, bool sized) {
            if (sized) b += sizeof(typename std::decay_t<decltype(a)>::value_type);
        });
        return b;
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

    template <class F>
    void for_each_array(F&& f) {  // the one list allocate() sizes and slot_bytes() counts
        for (auto* a : {&x, &y, &u, &v, &p, &n, &xb, &yb}) f(*a);
        f(kind);
        f(surface);
        f(id);
    }
    void allocate(std::size_t cap) {
        for_each_array([cap](auto& a) { a.assign(cap, typename std::decay_t<decltype(a)>::value_type{}); });
    }
    static std::size_t slot_bytes() {
        StateBackup none;
        std::size_t b = 0;
        none.for_each_array([&b](auto& a) { b += sizeof(typename std::decay_t<decltype(a)>::value_type); });
        return b;
    }
};

}  // namespace wcmps

// Open boundaries by particle recycling (Shibata et al. 2004; Shakibaeinia & Jin 2010).
//
// Inlet: a buffer [x_start, x_end] of INFLOW particles on lattice rows y_k, each row moving
// with its prescribed velocity u_k > 0 (flow in +x). The predictor moves them, nothing
// accelerates them; their pressure comes from the EOS like any particle, so the fluid
// downstream feels them as a moving boundary. An inflow particle that crosses x_end
// becomes FLUID. Every row keeps the distance s_k its particles travelled since the last
// one entered; when s_k >= l0 a particle is taken from the store and placed at
// x_start + (s_k - l0) on that row, so the discharge entering is sum_k u_k l0 per unit
// width: the prescribed one. Above the buffer the section is a wall: fluid that flows back
// over the buffer's top (the level downstream higher than the inlet depth) is put back
// downstream of x_end with its upstream velocity dropped.
// Outlet: fluid particles beyond x_out (or below y_min, a free fall) go back to the store.
// An outlet with an imposed level (a subcritical outflow) has instead a buffer [x_out,
// x_out + length]: fluid past x_out that moves downstream (u > 0) becomes OUTFLOW, keeps
// the horizontal velocity it had (its vertical one dropped: nothing accelerates it, so a
// kept v would carry it through the bed or out of the water) and carries the hydrostatic
// pressure rho g (level - y) (0 above the level), so the fluid upstream sees the imposed
// depth; it goes back to the store at the end of the buffer. Fluid put past x_out at rest or moving back (by particle
// shifting or a wall contact, not by its velocity) stays fluid until it moves downstream:
// an OUTFLOW particle at u <= 0 would never reach the buffer's end.
//
// The store is the index range [n_active, capacity) of the particle arrays, allocated up
// front; running out of it is Status::StoreEmpty (never a silent stop of the inflow).
// Spawned particles get fresh ids from a counter (ids stay unique through backups).
// Everything here is serial and in a fixed order: deterministic.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "particles.hpp"
#include "types.hpp"

namespace wcmps {

struct Inlet {
    double x_start = 0.0, x_end = 0.0;
    std::vector<double> row_y, row_u;  // lattice rows and their velocity (> 0)
    std::vector<double> travel;        // s_k: distance since the last particle entered
    double y_lo() const noexcept { return lo_; }  // lowest and highest row (set by OpenBoundaries::add_inlet)
    double y_hi() const noexcept { return hi_; }
    void cache_extent() {
        lo_ = row_y.empty() ? 0.0 : *std::min_element(row_y.begin(), row_y.end());
        hi_ = row_y.empty() ? 0.0 : *std::max_element(row_y.begin(), row_y.end());
    }

  private:
    double lo_ = 0.0, hi_ = 0.0;
};

struct Outlet {
    double x_out = 0.0;      // fluid with x > x_out is removed (free outflow) ...
    double y_min = -1e300;   // fluid with y < y_min is removed (falls out of the domain) ...
    double x_from = -1e300;  // ... where x > x_from (a nappe falling beyond a crest)
    double level = std::numeric_limits<double>::quiet_NaN();  // imposed free-surface elevation (NaN: free)
    double length = 0.0;     // buffer length of an imposed-level outlet
    bool imposed() const noexcept { return !std::isnan(level); }
};

class OpenBoundaries {
  public:
    bool empty() const noexcept { return inlets_.empty() && outlets_.empty(); }
    const std::vector<Inlet>& inlets() const noexcept { return inlets_; }
    const std::vector<Outlet>& outlets() const noexcept { return outlets_; }
    long long entered() const noexcept { return entered_; }
    long long removed() const noexcept { return removed_; }
    std::int32_t next_id() const noexcept { return next_id_; }

    void set_next_id(std::int32_t id) { next_id_ = id; }
    void add_inlet(Inlet in) {
        if (in.travel.size() != in.row_y.size()) in.travel.assign(in.row_y.size(), 0.0);
        in.cache_extent();
        inlets_.push_back(std::move(in));
        backup_valid_ = false;
    }
    void add_outlet(Outlet out) {
        outlets_.push_back(out);
        any_imposed_ = any_imposed_ || out.imposed();
        backup_valid_ = false;
    }

    // Pressure of OUTFLOW particles: hydrostatic below their outlet's level, with gravity
    // g_down (> 0) along -y; called by the pressure pass after the EOS.
    void impose_outflow_pressure(Particles& P, double rho, double g_down) const {
        if (!any_imposed_) return;
        for (std::size_t i = P.n_static; i < P.n_active; ++i) {
            if (P.kind[i] != kind_code(Kind::Outflow)) continue;
            double p = 0.0;
            for (const auto& o : outlets_)
                if (o.imposed() && P.x[i] >= o.x_out) { p = std::max(0.0, rho * g_down * (o.level - P.y[i])); break; }
            P.p[i] = p;
            P.surface[i] = p > 0.0 ? 0 : 1;
        }
    }
    std::vector<double> travel_state() const {
        std::vector<double> s;
        for (const auto& in : inlets_) s.insert(s.end(), in.travel.begin(), in.travel.end());
        return s;
    }
    // s: one entry per inlet row, in travel_state() order (the bindings check the length)
    void set_travel_state(const std::vector<double>& s) {
        std::size_t k = 0;
        for (auto& in : inlets_)
            for (auto& t : in.travel) t = k < s.size() ? s[k++] : t;
    }

    // One pass after the corrector. `changed` is set when particles entered or left (the
    // neighbour list must then be rebuilt).
    Status apply(Particles& P, double l0, double dt, std::string& message, bool& changed) {
        changed = false;
        const std::size_t ns = P.n_static;
        // 1. inflow particles past the inlet section become fluid; fluid that comes back
        // upstream of the section (over the buffer's top when the water downstream stands
        // higher than the inlet depth) meets the section as a wall: mirrored back
        // downstream of it, its upstream velocity dropped (mass kept)
        for (std::size_t i = ns; i < P.n_active; ++i) {
            if (P.kind[i] == kind_code(Kind::Fluid)) {
                for (const auto& in : inlets_) {
                    if (P.x[i] < in.x_end && P.x[i] > in.x_start - l0 && P.y[i] >= in.y_lo() - 0.5 * l0) {
                        P.x[i] = std::min(2.0 * in.x_end - P.x[i], in.x_end + 0.5 * l0);
                        P.u[i] = std::max(P.u[i], 0.0);
                        break;
                    }
                }
                continue;
            }
            if (P.kind[i] != kind_code(Kind::Inflow)) continue;
            for (const auto& in : inlets_) {
                if (P.x[i] >= in.x_end && P.y[i] >= in.y_lo() - 0.5 * l0 && P.y[i] <= in.y_hi() + 0.5 * l0) {
                    P.kind[i] = kind_code(Kind::Fluid);
                    break;
                }
            }
        }
        // 2. outlets: fluid beyond a free outlet, or beyond the buffer of an imposed-level
        // one, goes back to the store (swap with the last active); fluid entering an
        // imposed-level buffer becomes OUTFLOW
        if (!outlets_.empty()) {
            std::size_t i = ns;
            while (i < P.n_active) {
                bool out = false;
                const bool fl = P.kind[i] == kind_code(Kind::Fluid), of = P.kind[i] == kind_code(Kind::Outflow);
                if (fl || of) {
                    for (const auto& o : outlets_) {
                        if (P.y[i] < o.y_min && P.x[i] > o.x_from) out = true;
                        if (!o.imposed()) out = out || P.x[i] > o.x_out;
                        else if (P.x[i] > o.x_out + o.length) out = true;
                        else if (fl && P.x[i] > o.x_out && P.u[i] > 0.0) {
                            P.kind[i] = kind_code(Kind::Outflow);
                            P.v[i] = 0.0;
                        }
                    }
                }
                if (!out) { ++i; continue; }
                const std::size_t last = P.n_active - 1;
                if (i != last) swap_particles(P, i, last);
                P.kind[last] = kind_code(Kind::Stored);
                P.u[last] = 0.0; P.v[last] = 0.0; P.p[last] = 0.0;
                --P.n_active;
                ++removed_;
                changed = true;
            }
        }
        // 3. inlets: a new particle on each row that has moved one spacing
        for (auto& in : inlets_) {
            for (std::size_t k = 0; k < in.row_y.size(); ++k) {
                in.travel[k] += in.row_u[k] * dt;
                while (in.travel[k] >= l0) {
                    in.travel[k] -= l0;
                    if (P.n_active >= P.capacity) {
                        message = "open boundary store is empty: the inlet needs more particles than the "
                                  "capacity allows (raise the store size)";
                        return Status::StoreEmpty;
                    }
                    if (next_id_ == std::numeric_limits<std::int32_t>::max()) {  // ids are int32
                        message = "open boundary particle ids are exhausted: 2^31 - 1 particle ids "
                                  "have been given out, the most an int32 id can hold";
                        return Status::StoreEmpty;
                    }
                    const std::size_t s = P.n_active++;
                    P.x[s] = in.x_start + in.travel[k];
                    P.y[s] = in.row_y[k];
                    P.u[s] = in.row_u[k];
                    P.v[s] = 0.0;
                    P.p[s] = 0.0;
                    P.n[s] = 0.0;
                    P.xb[s] = P.x[s];
                    P.yb[s] = P.y[s];
                    P.kind[s] = kind_code(Kind::Inflow);
                    P.surface[s] = 0;
                    if (!P.nut.empty()) P.nut[s] = 0.0;
                    P.id[s] = next_id_++;
                    ++entered_;
                    changed = true;
                }
            }
        }
        return Status::Ok;
    }

    void on_reorder(const Particles&) {}  // nothing here refers to particle indices

    void save_backup() {
        // in place: the buffer keeps its capacity, so no allocation after the first backup
        b_travel_.clear();
        for (const auto& in : inlets_) b_travel_.insert(b_travel_.end(), in.travel.begin(), in.travel.end());
        b_next_id_ = next_id_;
        b_entered_ = entered_;
        b_removed_ = removed_;
        backup_valid_ = true;
    }
    void restore_backup() {
        if (!backup_valid_) return;
        set_travel_state(b_travel_);
        next_id_ = b_next_id_;
        entered_ = b_entered_;
        removed_ = b_removed_;
    }

  private:
    static void swap_particles(Particles& P, std::size_t a, std::size_t b) {
        for (auto* v : {&P.x, &P.y, &P.u, &P.v, &P.p, &P.n, &P.xb, &P.yb}) std::swap((*v)[a], (*v)[b]);
        if (!P.nut.empty()) std::swap(P.nut[a], P.nut[b]);
        for (auto* v : {&P.accx, &P.accy, &P.gvx, &P.gvy})
            if (!v->empty()) std::swap((*v)[a], (*v)[b]);
        std::swap(P.kind[a], P.kind[b]);
        std::swap(P.surface[a], P.surface[b]);
        std::swap(P.id[a], P.id[b]);
    }

    std::vector<Inlet> inlets_;
    std::vector<Outlet> outlets_;
    bool any_imposed_ = false;
    std::int32_t next_id_ = 0;
    long long entered_ = 0, removed_ = 0;
    std::vector<double> b_travel_;
    std::int32_t b_next_id_ = 0;
    long long b_entered_ = 0, b_removed_ = 0;
    bool backup_valid_ = false;
};

}  // namespace wcmps

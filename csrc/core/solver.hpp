// The WC-MPS time stepper (Shakibaeinia & Jin 2010, as used by Jafari Nodoushan 2023).
//
// One step (dt from the CFL limit of the previous step):
//   1. neighbour list: rebuilt (fluid reordered by cell) only when a particle moved more
//      than half the skin since the last build                    -> ensure_neighbors()
//   2. [viscous pass, skipped when nu == 0, Cs == 0 and k_s == 0]  -> viscous_pass()
//      [Smagorinsky eddy viscosity, skipped when Cs == 0]
//      [rough-wall friction on the first layer, skipped when k_s == 0]
//   3. predictor: u* = u + dt (g + visc), x* = x + dt u*            -> predictor()
//   4. number density n* at x*, Tait EOS, free surface n* < beta n0 -> pressure_pass()
//      ghost particles copy their wall particle's pressure (+ hydrostatic offset)
//   5. corrector: u' = -(dt/rho) grad p, u = u* + u', x = x* + dt u' -> corrector()
//      fused with the divergence guard (NaN, velocity bound, domain box) and u_max;
//      [wall contact of free-surface particles, skipped when wall_contact == 0]
//   6. [open boundaries, skipped when the scene has none]          -> open_boundaries()
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "config.hpp"
#include "eos.hpp"
#include "kernel.hpp"
#include "neighbors.hpp"
#include "open_boundary.hpp"
#include "operators.hpp"
#include "parallel.hpp"
#include "particles.hpp"

namespace wcmps {

struct AdvanceResult {
    Status status = Status::Ok;
    long long steps = 0;            // steps taken in this call
    std::string message;
    std::vector<std::int32_t> ids;  // offending particle ids (at most 16)
    long long bad_step = -1;        // step number at which the guard tripped
    double bad_time = 0.0;
};

class Solver {
  public:
    // Arrays in input order: static particles (wall, ghost) first, then fluid.
    // wall_of[i] for a ghost i is the index (< n_static) of its wall particle.
    Solver(const Config& cfg, const std::vector<double>& x, const std::vector<double>& y,
           const std::vector<double>& u, const std::vector<double>& v,
           const std::vector<std::int8_t>& kind, const std::vector<std::int32_t>& wall_of,
           std::size_t capacity, int threads)
        : cfg_(cfg) {
        check_config(cfg_);
        const std::size_t n = x.size();
        if (y.size() != n || u.size() != n || v.size() != n || kind.size() != n || wall_of.size() != n)
            throw std::invalid_argument("particle arrays must have equal length");
        if (capacity < n) throw std::invalid_argument("capacity below particle count");
        set_threads(threads);
        re_ = cfg_.re_ratio * cfg_.l0;
        skin_ = cfg_.skin_ratio * cfg_.l0;
        const LatticeConstants lc = lattice_constants(re_, cfg_.l0);
        n0_ = lc.n0;
        lambda_ = lc.lambda;
        if (!(n0_ > 0.0 && lambda_ > 0.0))  // re <= l0: no lattice neighbour inside the kernel
            throw std::invalid_argument("kernel radius too small: re must exceed the spacing l0 (re_ratio > 1)");
        nu_art_ = cfg_.artificial_viscosity * cfg_.c0 * cfg_.l0;  // fluid-fluid pairs only
        zeta_ = cfg_.bulk_viscosity * cfg_.c0 * cfg_.l0;            // bulk viscosity, corrector
        nu_lam_ = cfg_.viscosity + nu_art_ + zeta_;                  // for the time-step limit
        viscous_on_ = cfg_.viscosity + nu_art_ > 0.0 || cfg_.smagorinsky_cs > 0.0 ||
                      cfg_.wall_roughness > 0.0;  // the bulk term lives in the corrector
        turbulence_on_ = cfg_.smagorinsky_cs > 0.0;

        P_.allocate(capacity, turbulence_on_, cfg_.shifting > 0.0, zeta_ > 0.0, dynamic_wall());
        backup_.allocate(capacity);
        tmp_d_.resize(capacity);  // scratch: counted by scratch_slot_bytes(), with live_ below
        tmp_i8_.resize(capacity);
        tmp_i32_.resize(capacity);
        water_.assign(capacity, 0);
        std::size_t ns = 0;
        bool seen_dynamic = false;
        for (std::size_t i = 0; i < n; ++i) {
            if (kind[i] < kind_code(Kind::Fluid) || kind[i] > kind_code(Kind::Outflow))
                throw std::invalid_argument("unknown particle kind code " + std::to_string(kind[i]));
            const Kind k = static_cast<Kind>(kind[i]);
            const bool st = (k == Kind::Wall || k == Kind::Ghost);
            if (k == Kind::Stored) throw std::invalid_argument("stored particles cannot be given as input");
            if (st && seen_dynamic) throw std::invalid_argument("static particles must come first");
            if (!st) seen_dynamic = true;
            if (st) ++ns;
            P_.x[i] = x[i]; P_.y[i] = y[i]; P_.u[i] = u[i]; P_.v[i] = v[i];
            P_.kind[i] = kind[i];
            P_.id[i] = static_cast<std::int32_t>(i);
            P_.wall_of[i] = wall_of[i];
        }
        for (std::size_t i = 0; i < ns; ++i) {
            if (P_.is(i, Kind::Ghost)) {
                const auto w = P_.wall_of[i];
                if (w < 0 || static_cast<std::size_t>(w) >= ns || !P_.is(static_cast<std::size_t>(w), Kind::Wall))
                    throw std::invalid_argument("ghost particle without a valid wall particle");
            }
            P_.u[i] = 0.0; P_.v[i] = 0.0;
        }
        for (std::size_t i = n; i < capacity; ++i) P_.id[i] = static_cast<std::int32_t>(i);
        P_.n_static = ns;
        P_.n_active = n;
        for (std::size_t i = 0; i < ns; ++i)
            if (P_.is(i, Kind::Wall)) wall_end_ = i + 1;
        ob_.set_next_id(static_cast<std::int32_t>(n));

        grid_.configure(cfg_.xmin, cfg_.ymin, cfg_.xmax, cfg_.ymax, cell_size(cfg_));
        grid_.reserve(capacity);
        nl_.reserve(capacity, neighbor_stride(cfg_));
        pair_a_.assign(nl_.pair_capacity(), PairTerm(0));  // counted with the list in memory_bytes()
        live_.assign(capacity, 0);
        rebuild(true);
        dt_ = next_dt(0.0);
    }

    // One caller at a time: the bindings hold this while a call steps or changes the solver
    // (advance runs without the GIL, so a second Python thread could otherwise change the
    // open boundaries or the state under it). A second caller gets a clear error.
    std::unique_lock<std::mutex> exclusive() {
        std::unique_lock<std::mutex> lock(busy_, std::try_to_lock);
        if (!lock.owns_lock())
            throw std::runtime_error("this simulation is running in another thread: one call at a time");
        return lock;
    }

    // ------------------------------------------------------------------ accessors
    const Config& config() const noexcept { return cfg_; }
    Particles& particles() noexcept { return P_; }
    const Particles& particles() const noexcept { return P_; }
    OpenBoundaries& open_boundaries() noexcept { return ob_; }
    double time() const noexcept { return t_; }
    long long step_count() const noexcept { return step_; }
    double dt() const noexcept { return dt_; }
    double n0() const noexcept { return n0_; }
    double lambda() const noexcept { return lambda_; }
    double re() const noexcept { return re_; }
    double u_max() const noexcept { return umax_; }
    long long rebuilds() const noexcept { return rebuilds_; }
    long long wall_contacts() const noexcept { return contacts_; }  // contacts applied (see wall_contact_pass)
    int threads() const noexcept { return nt_; }
    // at most kMaxThreads (the Python side refuses more; an OpenMP team that cannot be
    // created aborts the process)
    void set_threads(int n) noexcept { nt_ = n > 0 ? std::min(n, kMaxThreads) : hardware_threads(); }
    static constexpr int kMaxThreads = 1024;
    const NeighborList& neighbors() const noexcept { return nl_; }
    bool viscous_on() const noexcept { return viscous_on_; }
    bool dynamic_wall() const noexcept { return cfg_.wall_pressure_extrapolated && cfg_.wall_pressure_dynamic; }
    bool turbulence_on() const noexcept { return turbulence_on_; }
    void reset_timers() { timers_.assign(timers_.size(), 0.0); }

    // Entries reserved per neighbour-list row: 2.5 times the lattice neighbours within
    // re + skin, plus 8 (a compressed row overflowing it is reported, never written past);
    // with refined walls (static_weight < 1) the lattice count of the denser wall lattice.
    static int neighbor_stride(const Config& cfg) noexcept {
        const double r = (cfg.re_ratio + cfg.skin_ratio) * cfg.l0;
        const double cell = cfg.l0 * cfg.l0 * (cfg.static_weight < 1.0 ? cfg.static_weight : 1.0);
        return static_cast<int>(std::ceil(2.5 * (M_PI * r * r / cell))) + 8;
    }
    // Bytes the constructor allocates for `capacity` particles (every array sized by it:
    // particles, backup, grid, neighbour list, and the solver's own scratch and pair terms
    // below), so that the Python side can refuse a capacity the machine cannot hold before
    // it is allocated. The particle, backup, grid and list sizes are counted by the classes
    // that allocate them.
    static double memory_bytes(const Config& cfg, std::size_t capacity) noexcept {
        const int s = neighbor_stride(cfg);
        const bool dyn = cfg.wall_pressure_extrapolated && cfg.wall_pressure_dynamic;
        const std::size_t particles =
            Particles::slot_bytes(cfg.smagorinsky_cs > 0.0, cfg.shifting > 0.0, cfg.bulk_viscosity > 0.0, dyn);
        const std::size_t list = NeighborList::slot_bytes(s) + sizeof(PairTerm) * static_cast<std::size_t>(s);
        return static_cast<double>(capacity) *
                   static_cast<double>(particles + StateBackup::slot_bytes() + CellGrid::slot_bytes() + list +
                                       scratch_slot_bytes()) +
               CellGrid::cell_bytes(cfg.xmin, cfg.ymin, cfg.xmax, cfg.ymax, cell_size(cfg));
    }
    // The neighbour grid's cell side: the search radius re plus the Verlet skin.
    static double cell_size(const Config& cfg) noexcept { return cfg.re_ratio * cfg.l0 + cfg.skin_ratio * cfg.l0; }
    // Cells the neighbour grid of this configuration's box has (NaN or inf for a box with no
    // valid extent); the constructor refuses more than CellGrid::kMaxCells.
    static double grid_cells(const Config& cfg) noexcept {
        return CellGrid::cell_count(cfg.xmin, cfg.ymin, cfg.xmax, cfg.ymax, cell_size(cfg));
    }
    const std::vector<double>& timers() const noexcept { return timers_; }

    // Gravity at time t (smooth cosine ramp over cfg.gravity_ramp seconds).
    double gravity_factor(double t) const noexcept {
        if (cfg_.gravity_ramp <= 0.0 || t >= cfg_.gravity_ramp) return 1.0;
        return 0.5 * (1.0 - std::cos(M_PI * t / cfg_.gravity_ramp));
    }

    // ------------------------------------------------------------------ stepping
    AdvanceResult advance(double t_end, long long max_steps) {
        AdvanceResult res;
        while (t_ < t_end * (1.0 - 1e-14) - 1e-300 && res.steps < max_steps) {
            if (cfg_.guard_interval > 0 && (step_ % cfg_.guard_interval == 0 || !backup_.valid)) save_backup();
            const double dt = std::min(dt_, t_end - t_);
            if (!(t_ + dt > t_)) {  // the clock would not move (a state set at a huge time): never loop on
                res.status = Status::TimeStalled;
                res.message = "the time step is below the float resolution of the simulated time";
                return res;
            }
            const long long step_before = step_;
            const double t_before = t_;
            const Status s = step(dt, res);  // a step that fails late (the open boundaries) has moved the clock
            ++res.steps;
            if (s != Status::Ok) {
                res.status = s;
                res.bad_step = step_before + 1;
                res.bad_time = t_before + dt;
                restore_last_good();
                return res;
            }
        }
        if (t_ < t_end * (1.0 - 1e-14) - 1e-300) res.status = Status::MaxSteps;
        return res;
    }

    // State restore for checkpoints: arrays in internal order (as returned by the views).
    void set_state(double t, double dt, long long step, std::size_t n_active,
                   const double* x, const double* y, const double* u, const double* v,
                   const double* p, const double* n, const double* xb, const double* yb,
                   const std::int8_t* kind, const std::int8_t* surface, const std::int32_t* id,
                   bool list_dirty = false) {
        if (n_active > P_.capacity || n_active < P_.n_static)
            throw std::invalid_argument("state size does not match the scene");
        if (step < 0 || step > (1LL << 62))  // the step counter must not overflow while it runs on
            throw std::invalid_argument("state step out of range (0 to 2^62)");
        // kinds first, nothing copied yet: the static particles keep theirs (a ghost reads
        // its wall particle's arrays), the others must be water
        for (std::size_t i = 0; i < n_active; ++i) {
            const bool ok = i < P_.n_static ? kind[i] == P_.kind[i] : is_water(kind[i]);
            if (!ok)
                throw std::invalid_argument("state kinds do not match the scene: static particles keep their kind,"
                                            " the others must be fluid, inflow or outflow");
        }
        for (std::size_t i = 0; i < n_active; ++i) {
            P_.x[i] = x[i]; P_.y[i] = y[i]; P_.u[i] = u[i]; P_.v[i] = v[i];
            P_.p[i] = p[i]; P_.n[i] = n[i]; P_.xb[i] = xb[i]; P_.yb[i] = yb[i];
            P_.kind[i] = kind[i]; P_.surface[i] = surface[i]; P_.id[i] = id[i];
        }
        P_.n_active = n_active;
        // not part of the state: a restored run starts the dynamic wall pressure from a = 0
        for (auto* a : {&P_.accx, &P_.accy}) std::fill(a->begin(), a->end(), 0.0);
        t_ = t; dt_ = dt; step_ = step;
        build_list_from_build_positions();
        // an open-boundary entry or removal in the step before the state was taken marks the
        // list for a full rebuild at the next step: restored too, so a restart is bitwise
        list_dirty_ = list_dirty;
        backup_.valid = false;
    }

    // Whether the next step rebuilds the neighbour list in full (part of the state).
    bool list_dirty() const noexcept { return list_dirty_; }

    // Back to the state saved at the start of the current guard interval, open boundaries
    // and counters included (what a failing step does); false when none is saved.
    bool restore_last_good() {
        if (!backup_.valid) return false;
        ob_.restore_backup();
        contacts_ = backup_contacts_;
        set_state(backup_.t, backup_.dt, backup_.step, backup_.n_active, backup_.x.data(), backup_.y.data(),
                  backup_.u.data(), backup_.v.data(), backup_.p.data(), backup_.n.data(), backup_.xb.data(),
                  backup_.yb.data(), backup_.kind.data(), backup_.surface.data(), backup_.id.data(),
                  backup_.list_dirty);
        return true;
    }

  private:
    // bytes per capacity slot of the solver's scratch arrays (constructor)
    static constexpr std::size_t scratch_slot_bytes() noexcept {
        return sizeof(double) + sizeof(std::int8_t) + 3 * sizeof(std::int32_t);  // tmp_d_, tmp_i8_, tmp_i32_, water_, live_
    }
    enum Timer { TNeighbors = 0, TViscous, TPredict, TPressure, TCorrect, TOpen, TShift, NTimers };

    Status step(double dt, AdvanceResult& res) {
        ensure_neighbors();
        const double gf = gravity_factor(t_);
        const double gx = cfg_.gx * gf, gy = cfg_.gy * gf;
        if (viscous_on_) viscous_pass();  // skipped entirely for inviscid, laminar-free scenes
        predictor(dt, gx, gy);
        ensure_neighbors();
        pressure_pass(gx, gy);
        const Status s = corrector(dt, res);
        if (s != Status::Ok) return s;
        if (cfg_.shifting > 0.0) shifting_pass();  // skipped unless particle shifting is on
        t_ += dt;
        ++step_;
        if (!ob_.empty()) {  // open-boundary pass only for scenes with inlets/outlets
            const double t0 = wtime();
            bool changed = false;
            const Status so = ob_.apply(P_, cfg_.l0, dt, res.message, changed);
            timers_[TOpen] += wtime() - t0;
            if (so != Status::Ok) return so;
            if (changed) list_dirty_ = true;
        }
        dt_ = next_dt(umax_);
        return Status::Ok;
    }

    double next_dt(double umax) const noexcept {
        if (cfg_.fixed_dt > 0.0) return cfg_.fixed_dt;
        double dt = cfg_.courant * cfg_.l0 / (cfg_.c0 + umax);
        const double nu_max = nu_lam_ + nut_max_;
        if (nu_max > 0.0) dt = std::min(dt, 0.125 * cfg_.l0 * cfg_.l0 / nu_max);
        const double g = std::hypot(cfg_.gx, cfg_.gy);
        if (g > 0.0) dt = std::min(dt, 0.25 * std::sqrt(cfg_.l0 / g));
        return std::min(dt, cfg_.dt_max);
    }

    bool is_dynamic(std::size_t i) const noexcept { return i >= P_.n_static; }

    void ensure_neighbors() {
        moved_ = 0.0;  // after a rebuild the build positions are the positions
        if (list_dirty_) {
            rebuild(true);
            return;
        }
        const std::size_t ns = P_.n_static, na = P_.n_active;
        double d2max = 0.0;
        const double* x = P_.x.data(); const double* y = P_.y.data();
        const double* xb = P_.xb.data(); const double* yb = P_.yb.data();
        const long long lo = static_cast<long long>(ns), hi = static_cast<long long>(na);
        WCMPS_OMP_FOR_MAX(nt_, d2max)
        for (long long i = lo; i < hi; ++i) {
            const double dx = x[i] - xb[i], dy = y[i] - yb[i];
            d2max = std::max(d2max, dx * dx + dy * dy);
        }
        // A pair closer than re now was closer than re + skin at the build if neither
        // particle moved more than skin/2.
        if (!(4.0 * d2max < skin_ * skin_)) rebuild(true);
        else moved_ = std::sqrt(d2max);
    }

    // How far a pair may have closed since the build: every particle moved at most moved_
    // (static ones not at all), so a pair now within re was within re + 2 moved_ then; the
    // pair loops run over that prefix of each row only (NeighborList::prefix).
    double pair_reach() const noexcept { return 2.0 * moved_; }

    // Reorder the dynamic range by cell, then build the list from the build positions.
    void rebuild(bool reorder) {
        const double t0 = wtime();
        if (reorder && (rebuilds_ % std::max(1, cfg_.reorder_interval) == 0)) reorder_dynamic();
        const std::size_t na = P_.n_active;
        std::copy(P_.x.begin(), P_.x.begin() + na, P_.xb.begin());
        std::copy(P_.y.begin(), P_.y.begin() + na, P_.yb.begin());
        build_list_from_build_positions();
        ++rebuilds_;
        list_dirty_ = false;
        timers_[TNeighbors] += wtime() - t0;
    }

    void build_list_from_build_positions() {
        const std::size_t na = P_.n_active;
        grid_.bin(P_.xb.data(), P_.yb.data(), na);
        const std::int8_t* kind = P_.kind.data();
        const std::size_t over = nl_.build(nt_, grid_, P_.xb.data(), P_.yb.data(), na, re_ + skin_, re_,
                                           [kind](std::size_t i) { return kind[i] != kind_code(Kind::Ghost); });
        overflow_ = over;
    }

    void reorder_dynamic() {
        const std::size_t ns = P_.n_static, nd = P_.n_active - P_.n_static;
        if (nd == 0) return;
        grid_.bin(P_.x.data() + ns, P_.y.data() + ns, nd);  // stable counting sort by cell
        auto gather_d = [&](std::vector<double>& a) {
            if (a.empty()) return;
            for (std::size_t k = 0; k < nd; ++k) tmp_d_[k] = a[ns + static_cast<std::size_t>(grid_.sorted(static_cast<std::int32_t>(k)))];
            std::copy(tmp_d_.begin(), tmp_d_.begin() + nd, a.begin() + ns);
        };
        auto gather_i8 = [&](std::vector<std::int8_t>& a) {
            for (std::size_t k = 0; k < nd; ++k) tmp_i8_[k] = a[ns + static_cast<std::size_t>(grid_.sorted(static_cast<std::int32_t>(k)))];
            std::copy(tmp_i8_.begin(), tmp_i8_.begin() + nd, a.begin() + ns);
        };
        auto gather_i32 = [&](std::vector<std::int32_t>& a) {
            for (std::size_t k = 0; k < nd; ++k) tmp_i32_[k] = a[ns + static_cast<std::size_t>(grid_.sorted(static_cast<std::int32_t>(k)))];
            std::copy(tmp_i32_.begin(), tmp_i32_.begin() + nd, a.begin() + ns);
        };
        for (auto* a : {&P_.x, &P_.y, &P_.u, &P_.v, &P_.p, &P_.n, &P_.nut, &P_.accx, &P_.accy, &P_.gvx, &P_.gvy}) gather_d(*a);
        gather_i8(P_.kind);
        gather_i8(P_.surface);
        gather_i32(P_.id);
        ob_.on_reorder(P_);
    }

    void viscous_pass() {
        const double t0 = wtime();
        const std::size_t na = P_.n_active, ns = P_.n_static;
        const std::int8_t* kind = P_.kind.data();
        auto fluid = [kind](std::size_t i) { return kind[i] == kind_code(Kind::Fluid); };
        double* nut = nullptr;
        if (viscous_reads_water(turbulence_on_, !cfg_.free_slip, nu_art_)) refresh_water_flags();
        if (turbulence_on_) {
            const double csl = cfg_.smagorinsky_cs * cfg_.l0;
            smagorinsky_viscosity(nt_, nl_, P_.x.data(), P_.y.data(), P_.u.data(), P_.v.data(), ns, na, re_, n0_,
                                  csl * csl, P_.nut.data(), fluid, pair_reach(),
                                  cfg_.free_slip ? water_.data() : nullptr, ns, cfg_.static_weight);
            nut = P_.nut.data();
            double m = 0.0;
            const long long nn = static_cast<long long>(na);
            WCMPS_OMP_FOR_MAX(nt_, m)
            for (long long i = 0; i < nn; ++i) m = std::max(m, nut[i]);
            nut_max_ = m;
        }
        viscous_acceleration(nt_, nl_, P_.x.data(), P_.y.data(), P_.u.data(), P_.v.data(), nut, water_.data(), ns, na, re_, n0_,
                             lambda_, cfg_.viscosity, nu_art_, !cfg_.free_slip, P_.ax.data(), P_.ay.data(), fluid,
                             pair_reach(), ns, cfg_.static_weight);
        if (cfg_.wall_roughness > 0.0)  // rough-wall friction on the first layer (operators.hpp)
            wall_friction(nt_, nl_, P_.x.data(), P_.y.data(), P_.u.data(), P_.v.data(), kind, wall_end_, ns, na, re_,
                          cfg_.l0, cfg_.wall_roughness, P_.ax.data(), P_.ay.data(), fluid, pair_reach());
        timers_[TViscous] += wtime() - t0;
    }

    // water_[i] = is_water(kind[i]) for the pair loops (int32: see operators.hpp), filled
    // from kind before each pass that reads it (kinds change with the open boundaries and
    // the order with every reorder; refilling costs far less than tracking either)
    void refresh_water_flags() {
        const std::int8_t* kind = P_.kind.data();
        std::int32_t* w = water_.data();
        const long long nn = static_cast<long long>(P_.n_active);
        WCMPS_OMP_FOR(nt_)
        for (long long i = 0; i < nn; ++i) w[i] = is_water(kind[i]) ? 1 : 0;
    }

    void predictor(double dt, double gx, double gy) {
        const double t0 = wtime();
        const long long lo = static_cast<long long>(P_.n_static), hi = static_cast<long long>(P_.n_active);
        double* x = P_.x.data(); double* y = P_.y.data();
        double* u = P_.u.data(); double* v = P_.v.data();
        const double* ax = P_.ax.data(); const double* ay = P_.ay.data();
        const std::int8_t* kind = P_.kind.data();
        const bool visc = viscous_on_;
        double* gvx = P_.gvx.empty() ? nullptr : P_.gvx.data();  // dynamic wall pressure only
        double* gvy = P_.gvy.empty() ? nullptr : P_.gvy.data();
        WCMPS_OMP_FOR(nt_)
        for (long long i = lo; i < hi; ++i) {
            if (kind[i] == kind_code(Kind::Fluid)) {
                const double au = gx + (visc ? ax[i] : 0.0), av = gy + (visc ? ay[i] : 0.0);
                u[i] += dt * au;
                v[i] += dt * av;
                if (gvx) { gvx[i] = au; gvy[i] = av; }
            }
            x[i] += dt * u[i];  // inflow particles move with their prescribed velocity
            y[i] += dt * v[i];
        }
        timers_[TPredict] += wtime() - t0;
    }

    void pressure_pass(double gx, double gy) {
        const double t0 = wtime();
        const std::size_t na = P_.n_active, ns = P_.n_static;
        const std::int8_t* kind = P_.kind.data();
        auto need_n = [kind](std::size_t i) { return kind[i] != kind_code(Kind::Ghost); };
        // two loops, wall rows [0, wall_end) then the dynamic rows [ns, na), so that the
        // ghost rows (no number density needed) do not leave one thread short of work; the
        // shifting gradient comes with n at no extra pair work
        const double *xs = P_.x.data(), *ys = P_.y.data();
        PairTerm* pa = pair_a_.data();
        // (the bulk viscosity's div u, dynamic rows only: walls keep 0 and are masked out)
        if (zeta_ > 0.0) refresh_water_flags();  // the list may have been rebuilt since the viscous pass
        const DivergenceInput div{P_.u.data(), P_.v.data(), water_.data(), n0_, P_.divu.data()};
        const bool grad = cfg_.shifting > 0.0;
        const double reach = pair_reach();
        double* gnx = grad ? P_.gnx.data() : nullptr;
        double* gny = grad ? P_.gny.data() : nullptr;
        for (const auto& [lo, hi] : {std::pair<std::size_t, std::size_t>{0, wall_end_}, {ns, na}}) {
            const DivergenceInput* d = zeta_ > 0.0 && lo == ns ? &div : nullptr;
            number_density_with(nt_, nl_, xs, ys, lo, hi, re_, P_.n.data(), gnx, gny, pa, live_.data(), reach, need_n, d, ns,
                                cfg_.static_weight);
        }
        const double rho = cfg_.rho, c0 = cfg_.c0, gam = cfg_.gamma, n0 = n0_;
        const double nsurf = cfg_.beta * n0_;
        const bool clip = cfg_.clip_negative_pressure;
        double* p = P_.p.data();
        const double* n = P_.n.data();
        std::int8_t* surf = P_.surface.data();
        const long long nn = static_cast<long long>(na);
        WCMPS_OMP_FOR(nt_)
        for (long long i = 0; i < nn; ++i) {
            if (kind[i] == kind_code(Kind::Ghost)) continue;
            const bool s = n[i] < nsurf;
            surf[i] = s ? 1 : 0;
            p[i] = s ? 0.0 : tait_pressure(n[i], n0, rho, c0, gam, clip);
        }
        ob_.impose_outflow_pressure(P_, rho, -gy);  // OUTFLOW: hydrostatic under the outlet level
        const double* x = P_.x.data(); const double* y = P_.y.data();
        const double wall_floor = cfg_.wall_pressure_floor;
        if (cfg_.wall_pressure_extrapolated) {
            // wall particles: kernel-weighted fluid pressure carried to the wall particle with
            // the hydrostatic term, p_w = sum W (p_j + rho b_j.(r_w - r_j)) / sum W, floored at
            // wall_pressure_floor; 0 without fluid neighbours. b_j = g for a static wall (Adami
            // et al. 2012); with the dynamic option b_j = g - a_j, a_j the fluid particle's
            // acceleration over the last step: the fluid next to a curved wall accelerates
            // normal to it (u^2/R), which g alone misses (a convex crest would read too high).
            const double re = re_;
            const double* accx = P_.accx.empty() ? nullptr : P_.accx.data();
            const double* accy = P_.accy.empty() ? nullptr : P_.accy.data();
            const long long nsw = static_cast<long long>(ns);
            WCMPS_OMP_FOR(nt_)
            for (long long ii = 0; ii < nsw; ++ii) {
                const std::size_t i = static_cast<std::size_t>(ii);
                if (kind[i] != kind_code(Kind::Wall)) continue;
                const std::int32_t* row = nl_.row(i);
                const int cnt = live_[i];  // entries within re at these positions (x*)
                double sw = 0.0, sp = 0.0;
                for (int k = 0; k < cnt; ++k) {
                    const std::int32_t j = row[k];
                    if (!is_water(kind[j])) continue;
                    const double dx = x[j] - x[i], dy = y[j] - y[i];
                    const double w = kernel_weight(std::sqrt(dx * dx + dy * dy), re);
                    const bool acc = accx && kind[j] == kind_code(Kind::Fluid);
                    const double bx = acc ? gx - accx[j] : gx, by = acc ? gy - accy[j] : gy;
                    sw += w;
                    sp += w * (p[j] - rho * (bx * dx + by * dy));
                }
                p[i] = sw > 0.0 ? std::max(wall_floor, sp / sw) : 0.0;
            }
        }
        // ghosts: wall particle's pressure plus the hydrostatic offset rho g.(r_g - r_w), floored
        // like the walls; 0 behind a dry wall particle (and behind a negative one unless the
        // floor allows wall suction)
        const std::int32_t* wall_of = P_.wall_of.data();
        const long long nsl = static_cast<long long>(ns);
        WCMPS_OMP_FOR(nt_)
        for (long long i = 0; i < nsl; ++i) {
            if (kind[i] != kind_code(Kind::Ghost)) continue;
            const std::int32_t w = wall_of[i];
            if (w < 0) { p[i] = 0.0; continue; }  // never for a scene the constructor accepted
            const double pw = p[w];
            double pg = 0.0;
            if (pw > 0.0 || (wall_floor < 0.0 && pw < 0.0))
                pg = std::max(wall_floor, pw + rho * (gx * (x[i] - x[w]) + gy * (y[i] - y[w])));
            p[i] = pg;
        }
        timers_[TPressure] += wtime() - t0;
    }

    Status corrector(double dt, AdvanceResult& res) {
        const double t0 = wtime();
        const std::size_t na = P_.n_active;
        const std::int8_t* kind = P_.kind.data();
        auto fluid = [kind](std::size_t i) { return kind[i] == kind_code(Kind::Fluid); };
        const bool shift = cfg_.shifting > 0.0;
        if (shift) near_surface_flags(nl_, pair_a_.data(), live_.data(), P_.surface.data(), na, P_.near_surface.data());
        pressure_acceleration(nt_, nl_, P_.x.data(), P_.y.data(), P_.p.data(), pair_a_.data(), live_.data(), P_.n_static, na, n0_,
                              cfg_.rho, cfg_.gradient, P_.ax.data(), P_.ay.data(), fluid,
                              zeta_ > 0.0 ? P_.divu.data() : nullptr, cfg_.rho * zeta_, kind);
        double* x = P_.x.data(); double* y = P_.y.data();
        double* u = P_.u.data(); double* v = P_.v.data();
        const double* ax = P_.ax.data(); const double* ay = P_.ay.data();
        const double vb2 = cfg_.velocity_bound * cfg_.velocity_bound;
        const double xmin = cfg_.xmin, xmax = cfg_.xmax, ymin = cfg_.ymin, ymax = cfg_.ymax;
        double umax2 = 0.0;
        int bad = 0;
        // dynamic wall pressure: the step's total acceleration (g + viscous + pressure) of each
        // fluid particle, read by the next pressure pass; 0 for inflow/outflow particles
        double* accx = P_.accx.empty() ? nullptr : P_.accx.data();
        double* accy = P_.accy.empty() ? nullptr : P_.accy.data();
        const double* gvx = P_.gvx.empty() ? nullptr : P_.gvx.data();
        const double* gvy = P_.gvy.empty() ? nullptr : P_.gvy.data();
        const long long lo = static_cast<long long>(P_.n_static), hi = static_cast<long long>(na);
        WCMPS_OMP_FOR_MAX_OR(nt_, umax2, bad)
        for (long long i = lo; i < hi; ++i) {
            if (kind[i] == kind_code(Kind::Fluid)) {
                const double du = dt * ax[i], dv = dt * ay[i];
                u[i] += du;
                v[i] += dv;
                x[i] += dt * du;
                y[i] += dt * dv;
                if (accx) { accx[i] = gvx[i] + ax[i]; accy[i] = gvy[i] + ay[i]; }
            } else if (accx) {
                accx[i] = 0.0;
                accy[i] = 0.0;
            }
            const double u2 = u[i] * u[i] + v[i] * v[i];
            if (!(u2 <= vb2) || !(x[i] >= xmin && x[i] <= xmax && y[i] >= ymin && y[i] <= ymax)) bad |= 1;
            else umax2 = std::max(umax2, u2);
        }
        umax_ = std::sqrt(umax2);
        // a failing step is rolled back: classify it as the guard saw it (the contact would
        // take the offending velocity away before classify_failure looks)
        if (!bad && cfg_.wall_contact > 0.0) wall_contact_pass();
        timers_[TCorrect] += wtime() - t0;
        if (overflow_ > 0) {
            res.message = "neighbour list overflow in " + std::to_string(overflow_) +
                          " rows: particles clustered (number-density collapse)";
            return Status::NeighborOverflow;
        }
        if (!bad) return Status::Ok;
        return classify_failure(res);
    }

    Status classify_failure(AdvanceResult& res) const {
        Status worst = Status::Ok;
        const double vb2 = cfg_.velocity_bound * cfg_.velocity_bound;
        for (std::size_t i = P_.n_static; i < P_.n_active; ++i) {
            const double u2 = P_.u[i] * P_.u[i] + P_.v[i] * P_.v[i];
            Status s = Status::Ok;
            if (!std::isfinite(P_.x[i]) || !std::isfinite(P_.y[i]) || !std::isfinite(u2)) s = Status::NonFinite;
            else if (!(u2 <= vb2)) s = Status::VelocityBound;
            else if (!(P_.x[i] >= cfg_.xmin && P_.x[i] <= cfg_.xmax && P_.y[i] >= cfg_.ymin && P_.y[i] <= cfg_.ymax))
                s = Status::LeftDomain;
            if (s == Status::Ok) continue;
            if (worst == Status::Ok || static_cast<int>(s) < static_cast<int>(worst)) worst = s;
            if (res.ids.size() < 16) res.ids.push_back(P_.id[i]);
        }
        switch (worst) {
            case Status::NonFinite: res.message = "NaN or inf in particle position or velocity"; break;
            case Status::VelocityBound: res.message = "particle velocity above the bound " + std::to_string(cfg_.velocity_bound) + " m/s"; break;
            case Status::LeftDomain: res.message = "particle left the domain box"; break;
            default: res.message = "divergence guard tripped"; break;
        }
        return worst == Status::Ok ? Status::NonFinite : worst;
    }

    // Wall contact. A free-surface particle (n* < beta n0) has p = 0 and lends none to the
    // wall particles near it, so no pressure force stops it at a dry wall: a spray particle
    // falling onto a dry bed passes into the wall layers, where the EOS later throws it out
    // at many times the flow speed. Such a particle closer than d_c = wall_contact * l0 to
    // a wall or ghost particle loses its velocity component towards the nearest one and is
    // put back to distance d_c from it (an inelastic contact). With d_c > l0 / 2 and a
    // step shorter than C l0, it is caught before it crosses a row of wall particles
    // spaced l0. Particles inside the fluid (p > 0) never need it: the pressure holds
    // them at about l0. Rows are independent (walls do not move): deterministic.
    void wall_contact_pass() {
        const double dc = cfg_.wall_contact * cfg_.l0;
        const double dc2 = dc * dc, tiny2 = 1e-24 * cfg_.l0 * cfg_.l0;
        const std::int32_t ns = static_cast<std::int32_t>(P_.n_static);
        double* x = P_.x.data(); double* y = P_.y.data();
        double* u = P_.u.data(); double* v = P_.v.data();
        const std::int8_t* kind = P_.kind.data();
        const std::int8_t* surf = P_.surface.data();
        long long hits = 0;
        const long long lo = static_cast<long long>(ns), hi = static_cast<long long>(P_.n_active);
        WCMPS_OMP_FOR_SUM(nt_, hits)
        for (long long ii = lo; ii < hi; ++ii) {
            const std::size_t i = static_cast<std::size_t>(ii);
            if (kind[i] != kind_code(Kind::Fluid) || !surf[i]) continue;
            const std::int32_t* row = nl_.row(i);
            const int cnt = nl_.count(i);
            double best = dc2;
            std::int32_t jb = -1;
            for (int k = 0; k < cnt; ++k) {
                const std::int32_t j = row[k];
                if (j >= ns) continue;
                const double dx = x[i] - x[j], dy = y[i] - y[j];
                const double d2 = dx * dx + dy * dy;
                if (d2 < best) { best = d2; jb = j; }
            }
            if (jb < 0 || best < tiny2) continue;
            const double d = std::sqrt(best);
            const double ex = (x[i] - x[jb]) / d, ey = (y[i] - y[jb]) / d;
            const double vn = u[i] * ex + v[i] * ey;
            if (vn < 0.0) { u[i] -= vn * ex; v[i] -= vn * ey; }
            x[i] += (dc - d) * ex;
            y[i] += (dc - d) * ey;
            ++hits;
        }
        contacts_ += hits;
    }

    // Particle shifting (Fickian form, Lind et al. 2012, with the MPS kernel):
    //   dr_i = -kappa l0^2 grad(n)_i / n0, capped at 0.05 l0 per step,
    // with grad n from the pressure pass (at x*, fused with n) and no shift for particles
    // on or next to the free surface (flags from near_surface_flags in the corrector),
    // which keeps the surface from expanding. No pair loop of its own.
    void shifting_pass() {
        const double t0 = wtime();
        const std::size_t na = P_.n_active;
        const std::int8_t* kind = P_.kind.data();
        const std::int8_t* near = P_.near_surface.data();
        const double coef = cfg_.shifting * cfg_.l0 * cfg_.l0 / n0_;
        double* x = P_.x.data(); double* y = P_.y.data();
        const double* gx = P_.gnx.data(); const double* gy = P_.gny.data();
        const double lim = 0.05 * cfg_.l0;  // cap the shift per step
        const long long lo = static_cast<long long>(P_.n_static), hi = static_cast<long long>(na);
        WCMPS_OMP_FOR(nt_)
        for (long long i = lo; i < hi; ++i) {
            if (kind[i] != kind_code(Kind::Fluid) || near[i]) continue;
            const double sx = -coef * gx[i], sy = -coef * gy[i];
            const double d = std::sqrt(sx * sx + sy * sy);
            const double f = d > lim ? lim / d : 1.0;
            x[i] += f * sx;
            y[i] += f * sy;
        }
        timers_[TShift] += wtime() - t0;
    }

    void save_backup() {
        const std::size_t na = P_.n_active;
        auto cp = [na](const auto& src, auto& dst) { std::copy(src.begin(), src.begin() + na, dst.begin()); };
        cp(P_.x, backup_.x); cp(P_.y, backup_.y); cp(P_.u, backup_.u); cp(P_.v, backup_.v);
        cp(P_.p, backup_.p); cp(P_.n, backup_.n); cp(P_.xb, backup_.xb); cp(P_.yb, backup_.yb);
        cp(P_.kind, backup_.kind); cp(P_.surface, backup_.surface); cp(P_.id, backup_.id);
        backup_.n_active = na; backup_.t = t_; backup_.dt = dt_; backup_.step = step_;
        backup_.list_dirty = list_dirty_;
        backup_contacts_ = contacts_;
        backup_.valid = true;
        ob_.save_backup();
    }

    static double wtime() noexcept {
#if defined(WCMPS_HAVE_OPENMP)
        return omp_get_wtime();
#else
        return 0.0;
#endif
    }

    Config cfg_;
    std::mutex busy_;  // exclusive()
    Particles P_;
    StateBackup backup_;
    CellGrid grid_;
    NeighborList nl_;
    OpenBoundaries ob_;
    std::vector<double> tmp_d_;
    std::vector<PairTerm> pair_a_;  // W / r^2 per neighbour-list entry at x* (pressure pass -> corrector)
    std::vector<std::int32_t> live_;  // per row: entries up to the last within re at x* (same passes)
    std::vector<std::int8_t> tmp_i8_;
    std::vector<std::int32_t> tmp_i32_;
    std::vector<std::int32_t> water_;  // is_water(kind) as int32 for the pair loops (operators.hpp)
    std::vector<double> timers_ = std::vector<double>(NTimers, 0.0);
    double nu_lam_ = 0.0, nu_art_ = 0.0, zeta_ = 0.0;
    double re_ = 0.0, skin_ = 0.0, n0_ = 0.0, lambda_ = 0.0;
    double t_ = 0.0, dt_ = 0.0, umax_ = 0.0, nut_max_ = 0.0;
    double moved_ = 0.0;  // largest displacement since the list build, at the last check
    long long step_ = 0, rebuilds_ = 0, contacts_ = 0, backup_contacts_ = 0;
    std::size_t overflow_ = 0;
    std::size_t wall_end_ = 0;  // one past the last wall particle (static, never reordered)
    int nt_ = 1;
    bool viscous_on_ = false, turbulence_on_ = false, list_dirty_ = false;
};

}  // namespace wcmps

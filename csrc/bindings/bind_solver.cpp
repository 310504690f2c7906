// Bindings of the solver: configuration, construction, stepping (GIL released) and
// zero-copy views of the particle arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/solver.hpp"

namespace py = pybind11;
using wcmps::Config;
using wcmps::Solver;

namespace {

template <class T>
std::vector<T> to_vector(const py::array_t<T, py::array::c_style | py::array::forcecast>& a) {
    if (a.ndim() != 1) throw std::invalid_argument("expected a 1-D array");
    return std::vector<T>(a.data(), a.data() + a.size());
}

// A numpy view of solver memory; the view keeps the Python solver object alive.
template <class T>
py::array_t<T> view(py::object owner, const std::vector<T>& v, std::size_t n) {
    return py::array_t<T>({static_cast<py::ssize_t>(n)}, {static_cast<py::ssize_t>(sizeof(T))}, v.data(), owner);
}

// The same view, not writeable: for arrays whose values the core trusts as indices or
// codes (a ghost's kind sends it to its wall particle's arrays).
template <class T>
py::array_t<T> read_only(py::array_t<T> a) {
    a.attr("setflags")(py::arg("write") = false);
    return a;
}

}  // namespace

void register_solver(py::module_& m) {
    py::enum_<wcmps::PressureGradient>(m, "PressureGradient")
        .value("standard", wcmps::PressureGradient::Standard)
        .value("min", wcmps::PressureGradient::Min)
        .value("symmetric", wcmps::PressureGradient::Symmetric);

    py::enum_<wcmps::Status>(m, "Status")
        .value("ok", wcmps::Status::Ok)
        .value("non_finite", wcmps::Status::NonFinite)
        .value("velocity_bound", wcmps::Status::VelocityBound)
        .value("left_domain", wcmps::Status::LeftDomain)
        .value("neighbor_overflow", wcmps::Status::NeighborOverflow)
        .value("store_empty", wcmps::Status::StoreEmpty)
        .value("max_steps", wcmps::Status::MaxSteps)
        .value("time_stalled", wcmps::Status::TimeStalled);

    py::class_<Config>(m, "Config")
        .def(py::init<>())
        .def_readwrite("l0", &Config::l0)
        .def_readwrite("re_ratio", &Config::re_ratio)
        .def_readwrite("rho", &Config::rho)
        .def_readwrite("c0", &Config::c0)
        .def_readwrite("gamma", &Config::gamma)
        .def_readwrite("beta", &Config::beta)
        .def_readwrite("courant", &Config::courant)
        .def_readwrite("viscosity", &Config::viscosity)
        .def_readwrite("smagorinsky_cs", &Config::smagorinsky_cs)
        .def_readwrite("artificial_viscosity", &Config::artificial_viscosity)
        .def_readwrite("bulk_viscosity", &Config::bulk_viscosity)
        .def_readwrite("shifting", &Config::shifting)
        .def_readwrite("wall_contact", &Config::wall_contact)
        .def_readwrite("wall_roughness", &Config::wall_roughness)
        .def_readwrite("static_weight", &Config::static_weight)
        .def_readwrite("gx", &Config::gx)
        .def_readwrite("gy", &Config::gy)
        .def_readwrite("gravity_ramp", &Config::gravity_ramp)
        .def_readwrite("dt_max", &Config::dt_max)
        .def_readwrite("fixed_dt", &Config::fixed_dt)
        .def_readwrite("clip_negative_pressure", &Config::clip_negative_pressure)
        .def_readwrite("free_slip", &Config::free_slip)
        .def_readwrite("wall_pressure_extrapolated", &Config::wall_pressure_extrapolated)
        .def_readwrite("wall_pressure_dynamic", &Config::wall_pressure_dynamic)
        .def_readwrite("wall_pressure_floor", &Config::wall_pressure_floor)
        .def_readwrite("gradient", &Config::gradient)
        .def_readwrite("skin_ratio", &Config::skin_ratio)
        .def_readwrite("velocity_bound", &Config::velocity_bound)
        .def_readwrite("xmin", &Config::xmin)
        .def_readwrite("xmax", &Config::xmax)
        .def_readwrite("ymin", &Config::ymin)
        .def_readwrite("ymax", &Config::ymax)
        .def_readwrite("guard_interval", &Config::guard_interval)
        .def_readwrite("reorder_interval", &Config::reorder_interval);

    py::class_<wcmps::AdvanceResult>(m, "AdvanceResult")
        .def_readonly("status", &wcmps::AdvanceResult::status)
        .def_readonly("steps", &wcmps::AdvanceResult::steps)
        .def_readonly("message", &wcmps::AdvanceResult::message)
        .def_readonly("ids", &wcmps::AdvanceResult::ids)
        .def_readonly("bad_step", &wcmps::AdvanceResult::bad_step)
        .def_readonly("bad_time", &wcmps::AdvanceResult::bad_time);

    using ArrD = py::array_t<double, py::array::c_style | py::array::forcecast>;
    using ArrI8 = py::array_t<std::int8_t, py::array::c_style | py::array::forcecast>;
    using ArrI32 = py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>;

    m.def("memory_bytes", [](const Config& cfg, std::size_t capacity) {
              wcmps::check_config(cfg);  // the stride's cast needs a sane re/l0 and skin
              return Solver::memory_bytes(cfg, capacity);
          }, py::arg("config"), py::arg("capacity"),
          "Bytes a Solver with this configuration allocates for `capacity` particles.");
    m.def("grid_cells", [](const Config& cfg) { return Solver::grid_cells(cfg); }, py::arg("config"),
          "Cells of the neighbour grid a Solver with this configuration builds over its box (cell side\n"
          "re + skin; NaN or inf for a box with no valid extent). The Solver refuses more than\n"
          "max_grid_cells().");
    m.def("max_grid_cells", [] { return wcmps::CellGrid::kMaxCells; },
          "The most neighbour-grid cells a Solver accepts.");

    py::class_<Solver>(m, "Solver")
        .def(py::init([](const Config& cfg, ArrD x, ArrD y, ArrD u, ArrD v, ArrI8 kind, ArrI32 wall_of,
                         std::size_t capacity, int threads) {
                 return std::make_unique<Solver>(cfg, to_vector(x), to_vector(y), to_vector(u), to_vector(v),
                                                 to_vector(kind), to_vector(wall_of), capacity, threads);
             }),
             py::arg("config"), py::arg("x"), py::arg("y"), py::arg("u"), py::arg("v"), py::arg("kind"),
             py::arg("wall_of"), py::arg("capacity"), py::arg("threads") = 0)
        .def("advance", [](Solver& s, double t_end, long long max_steps) {
                 auto busy = s.exclusive();  // with the GIL held: a second caller is refused, not raced
                 py::gil_scoped_release nogil;
                 return s.advance(t_end, max_steps);
             }, py::arg("t_end"), py::arg("max_steps"),
             "Step until time t_end or max_steps; returns an AdvanceResult. Raises RuntimeError while\n"
             "another thread is running this solver.")
        .def("restore_backup", [](Solver& s) {
                 auto busy = s.exclusive();
                 return s.restore_last_good();
             },
             "Go back to the state saved at the start of the current guard interval (as the core's own\n"
             "guard does on a failure); False, and nothing changed, when there is none.")
        .def("add_inlet", [](Solver& s, double x_start, double x_end, ArrD row_y, ArrD row_u, ArrD travel) {
                 wcmps::Inlet in;
                 in.x_start = x_start;
                 in.x_end = x_end;
                 in.row_y = to_vector(row_y);
                 in.row_u = to_vector(row_u);
                 in.travel = to_vector(travel);
                 if (in.row_y.empty() || in.row_y.size() != in.row_u.size() || in.travel.size() != in.row_y.size())
                     throw std::invalid_argument("inlet rows: row_y, row_u and travel need one equal, non-zero length");
                 for (double u : in.row_u)
                     if (!(u > 0.0) || !std::isfinite(u)) throw std::invalid_argument("inlet velocities must be positive");
                 for (std::size_t k = 0; k < in.row_y.size(); ++k)  // a NaN travel would stop the inflow silently
                     if (!std::isfinite(in.row_y[k]) || !std::isfinite(in.travel[k]) || in.travel[k] < 0.0)
                         throw std::invalid_argument("inlet rows: row_y and travel must be finite, travel >= 0");
                 if (!std::isfinite(x_start) || !std::isfinite(x_end))
                     throw std::invalid_argument("inlet buffer ends must be finite");
                 if (!(x_end > x_start)) throw std::invalid_argument("inlet buffer needs x_end > x_start");
                 auto busy = s.exclusive();
                 s.open_boundaries().add_inlet(std::move(in));
             }, py::arg("x_start"), py::arg("x_end"), py::arg("row_y"), py::arg("row_u"), py::arg("travel"),
             "Add an inlet: INFLOW rows y_k moving at u_k through the buffer [x_start, x_end].")
        .def("add_outlet", [](Solver& s, double x_out, double y_min, double x_from, double level, double length) {
                 wcmps::Outlet o;
                 o.x_out = x_out; o.y_min = y_min; o.x_from = x_from; o.level = level; o.length = length;
                 if (o.imposed() && !(std::isfinite(level) && length > 0.0))
                     throw std::invalid_argument("an imposed-level outlet needs a finite level and a positive buffer length");
                 auto busy = s.exclusive();
                 s.open_boundaries().add_outlet(o);
             }, py::arg("x_out"), py::arg("y_min"), py::arg("x_from") = -1e300,
             py::arg("level") = std::numeric_limits<double>::quiet_NaN(), py::arg("length") = 0.0,
             "Add an outlet: fluid with x > x_out (or, with a level, beyond the buffer [x_out, x_out + length],\n"
             "in which it carries the hydrostatic pressure under the level), or with y < y_min where x > x_from,\n"
             "is removed.")
        .def_property_readonly("entered", [](Solver& s) { return s.open_boundaries().entered(); })
        .def_property_readonly("removed", [](Solver& s) { return s.open_boundaries().removed(); })
        .def_property("inlet_travel", [](Solver& s) { return s.open_boundaries().travel_state(); },
                      [](Solver& s, const std::vector<double>& v) {
                          for (double t : v)
                              if (!std::isfinite(t) || t < 0.0)
                                  throw std::invalid_argument("inlet travel must be finite and >= 0");
                          auto busy = s.exclusive();
                          const std::size_t rows = s.open_boundaries().travel_state().size();
                          if (v.size() != rows)
                              throw std::invalid_argument("inlet travel needs one entry per inlet row (" +
                                                          std::to_string(rows) +
                                                          "), got " + std::to_string(v.size()));
                          s.open_boundaries().set_travel_state(v);
                      })
        .def_property("next_id", [](Solver& s) { return s.open_boundaries().next_id(); },
                      [](Solver& s, std::int32_t v) {
                          if (v < 0) throw std::invalid_argument("next_id must be >= 0");
                          auto busy = s.exclusive();
                          s.open_boundaries().set_next_id(v);
                      })
        .def_property_readonly("time", &Solver::time)
        .def_property_readonly("step", &Solver::step_count)
        .def_property_readonly("dt", &Solver::dt)
        .def_property_readonly("n0", &Solver::n0)
        .def_property_readonly("lam", &Solver::lambda)
        .def_property_readonly("re", &Solver::re)
        .def_property_readonly("u_max", &Solver::u_max)
        .def_property_readonly("rebuilds", &Solver::rebuilds)
        .def_property_readonly("wall_contacts", &Solver::wall_contacts)
        .def_property_readonly("viscous_on", &Solver::viscous_on)
        .def_property_readonly("turbulence_on", &Solver::turbulence_on)
        .def_property_readonly("n_active", [](const Solver& s) { return s.particles().n_active; })
        .def_property_readonly("n_static", [](const Solver& s) { return s.particles().n_static; })
        .def_property_readonly("capacity", [](const Solver& s) { return s.particles().capacity; })
        .def_property("threads", &Solver::threads, [](Solver& s, int n) {
            auto busy = s.exclusive();
            s.set_threads(n);
        })
        .def("timers", [](const Solver& s) {
            const auto& t = s.timers();
            py::dict d;
            const char* names[] = {"neighbors", "viscous", "predict", "pressure", "correct", "open", "shift"};  // Timer order
            for (std::size_t i = 0; i < t.size(); ++i) d[names[i]] = t[i];
            return d;
        })
        .def("reset_timers", [](Solver& s) {
            auto busy = s.exclusive();  // advance writes the timers without the GIL
            s.reset_timers();
        })
        .def("gravity_factor", &Solver::gravity_factor)
        .def("view", [](py::object self, const std::string& name) -> py::object {
            Solver& s = self.cast<Solver&>();
            { auto busy = s.exclusive(); }  // not while another thread advances it: the arrays are changing
            const auto& P = s.particles();
            const std::size_t n = P.n_active;
            if (name == "x") return view(self, P.x, n);
            if (name == "y") return view(self, P.y, n);
            if (name == "u") return view(self, P.u, n);
            if (name == "v") return view(self, P.v, n);
            if (name == "p") return view(self, P.p, n);
            if (name == "n") return view(self, P.n, n);
            if (name == "xb") return view(self, P.xb, n);
            if (name == "yb") return view(self, P.yb, n);
            if (name == "kind") return read_only(view(self, P.kind, n));  // the core indexes by kind: never written
            if (name == "surface") return view(self, P.surface, n);
            if (name == "id") return read_only(view(self, P.id, n));
            if (name == "nut") {
                if (P.nut.empty()) return py::none();
                return view(self, P.nut, n);
            }
            throw py::key_error("unknown particle field: " + name);
        }, py::arg("name"), "Numpy view of an active particle array (internal order): read-only for kind and id, writeable\n"
           "but unchecked for the others (a hook for tests; Simulation.view returns read-only views).")
        .def_property_readonly("list_dirty", &Solver::list_dirty,
                               "Whether the next step rebuilds the neighbour list in full (part of the state)")
        .def("set_state", [](Solver& s, double t, double dt, long long step, ArrD x, ArrD y, ArrD u, ArrD v,
                             ArrD p, ArrD n, ArrD xb, ArrD yb, ArrI8 kind, ArrI8 surface, ArrI32 id,
                             bool list_dirty) {
            const auto na = static_cast<std::size_t>(x.size());
            for (auto nd : {x.ndim(), y.ndim(), u.ndim(), v.ndim(), p.ndim(), n.ndim(), xb.ndim(), yb.ndim(), kind.ndim(),
                            surface.ndim(), id.ndim()})
                if (nd != 1) throw std::invalid_argument("state arrays must be 1-D");
            for (auto sz : {y.size(), u.size(), v.size(), p.size(), n.size(), xb.size(), yb.size(), kind.size(),
                            surface.size(), id.size()})
                if (static_cast<std::size_t>(sz) != na) throw std::invalid_argument("state arrays differ in length");
            auto busy = s.exclusive();
            s.set_state(t, dt, step, na, x.data(), y.data(), u.data(), v.data(), p.data(), n.data(), xb.data(),
                        yb.data(), kind.data(), surface.data(), id.data(), list_dirty);
        }, py::arg("t"), py::arg("dt"), py::arg("step"), py::arg("x"), py::arg("y"), py::arg("u"), py::arg("v"),
           py::arg("p"), py::arg("n"), py::arg("xb"), py::arg("yb"), py::arg("kind"), py::arg("surface"),
           py::arg("id"), py::arg("list_dirty") = false);
}

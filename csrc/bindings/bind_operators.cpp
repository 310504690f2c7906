// Bindings of the MPS operators on arbitrary point sets (used by the tests and by the
// probes); each call builds its own neighbour list.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/kernel.hpp"
#include "core/neighbors.hpp"
#include "core/operators.hpp"

namespace py = pybind11;
using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;

namespace {

struct PointSet {
    wcmps::CellGrid grid;
    wcmps::NeighborList nl;
    std::size_t n = 0;
};

void check_same(const Arr& a, const Arr& b, const char* what) {
    if (a.ndim() != 1 || b.ndim() != 1 || a.shape(0) != b.shape(0))
        throw std::invalid_argument(std::string(what) + ": expected 1-D arrays of equal length");
}

void build(PointSet& ps, const double* x, const double* y, std::size_t n, double radius, double inner = -1.0) {
    if (!(radius > 0.0) || !std::isfinite(radius)) throw std::invalid_argument("radius must be positive");
    if (inner < 0.0) inner = radius;
    double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(x[i]) || !std::isfinite(y[i])) throw std::invalid_argument("non-finite coordinate");
        if (i == 0) { xmin = xmax = x[0]; ymin = ymax = y[0]; }
        xmin = std::min(xmin, x[i]); xmax = std::max(xmax, x[i]);
        ymin = std::min(ymin, y[i]); ymax = std::max(ymax, y[i]);
    }
    const double span = std::max(xmax - xmin, ymax - ymin);
    if (span / radius > 1e5) throw std::invalid_argument("point cloud too large for the radius (grid > 1e5 cells wide)");
    ps.n = n;
    ps.grid.configure(xmin, ymin, xmax, ymax, radius);
    ps.grid.reserve(std::max<std::size_t>(n, 1));
    ps.grid.bin(x, y, n);
    // stride: the densest cell neighbourhood bounds the count
    int stride = 1;
    for (std::size_t i = 0; i < n; ++i) {
        const int c = ps.grid.cell_of(i);
        const int cx = ps.grid.cell_x(c), cy = ps.grid.cell_y(c);
        int cnt = 0;
        for (int oy = -1; oy <= 1; ++oy)
            for (int ox = -1; ox <= 1; ++ox) {
                const int xx = cx + ox, yy = cy + oy;
                if (xx < 0 || yy < 0 || xx >= ps.grid.nx() || yy >= ps.grid.ny()) continue;
                const int cc = yy * ps.grid.nx() + xx;
                cnt += ps.grid.end(cc) - ps.grid.begin(cc);
            }
        stride = std::max(stride, cnt);
    }
    // two int32 buffers of n x stride entries: refuse a cloud that would need gigabytes
    if (static_cast<double>(n) * stride > 2.5e8)
        throw std::invalid_argument("point cloud too dense for the neighbour list (points x densest neighbourhood"
                                    " above 2.5e8): use fewer points or a smaller radius");
    ps.nl.reserve(std::max<std::size_t>(n, 1), stride);
    ps.nl.build(1, ps.grid, x, y, n, radius, inner, [](std::size_t) { return true; });
}

auto all = [](std::size_t) { return true; };

// The first row_len(i) entries of every row as pair arrays (I, J), in row order.
template <class RowLen>
py::tuple row_pairs(const PointSet& ps, RowLen row_len) {
    std::size_t total = 0;
    for (std::size_t i = 0; i < ps.n; ++i) total += static_cast<std::size_t>(row_len(i));
    py::array_t<std::int32_t> I(static_cast<py::ssize_t>(total)), J(static_cast<py::ssize_t>(total));
    auto* pi = I.mutable_data();
    auto* pj = J.mutable_data();
    std::size_t k = 0;
    for (std::size_t i = 0; i < ps.n; ++i) {
        const auto* row = ps.nl.row(i);
        const int len = row_len(i);
        for (int c = 0; c < len; ++c, ++k) { pi[k] = static_cast<std::int32_t>(i); pj[k] = row[c]; }
    }
    return py::make_tuple(I, J);
}

}  // namespace

void register_operators(py::module_& m) {
    m.def("kernel", [](Arr r, double re) {
        auto out = Arr(r.request().shape);
        auto* o = out.mutable_data();
        const auto* ri = r.data();
        for (py::ssize_t i = 0; i < r.size(); ++i) o[i] = wcmps::kernel_weight(ri[i], re);
        return out;
    }, py::arg("r"), py::arg("re"), "Kernel W(r) = (1 - r/re)^3 for r < re.");

    m.def("lattice_constants", [](double re, double l0) {
        // the sums loop (2 re/l0 + 3)^2 times, holding the GIL: a sane ratio only
        if (!(std::isfinite(l0) && l0 > 0.0 && std::isfinite(re) && re >= 0.0 && re / l0 <= 64.0))
            throw std::invalid_argument("lattice_constants: l0 must be finite and > 0, re in [0, 64 l0]");
        const auto c = wcmps::lattice_constants(re, l0);
        return py::make_tuple(c.n0, c.lambda);
    }, py::arg("re"), py::arg("l0"), "(n0, lambda) of a full square lattice of spacing l0.");

    m.def("neighbor_pairs", [](Arr x, Arr y, double radius) {
        check_same(x, y, "neighbor_pairs");
        PointSet ps;
        const std::size_t n = static_cast<std::size_t>(x.shape(0));
        build(ps, x.data(), y.data(), n, radius);
        return row_pairs(ps, [&](std::size_t i) { return ps.nl.count(i); });
    }, py::arg("x"), py::arg("y"), py::arg("radius"),
       "All ordered pairs (i, j), i != j, with |r_i - r_j| < radius, by the cell-linked search.");

    m.def("neighbor_prefix_pairs", [](Arr x, Arr y, double radius, double inner, double reach) {
        check_same(x, y, "neighbor_prefix_pairs");
        if (!(inner > 0.0) || !(inner <= radius)) throw std::invalid_argument("need 0 < inner <= radius");
        if (!(reach >= 0.0)) throw std::invalid_argument("reach must be >= 0");
        PointSet ps;
        const std::size_t n = static_cast<std::size_t>(x.shape(0));
        build(ps, x.data(), y.data(), n, radius, inner);
        return row_pairs(ps, [&](std::size_t i) { return ps.nl.prefix(i, reach); });
    }, py::arg("x"), py::arg("y"), py::arg("radius"), py::arg("inner"), py::arg("reach"),
       "The entries (i, j) of each row, in row order (by distance level), that a pair loop with\n"
       "interaction radius inner visits when the points have moved by at most reach / 2 since\n"
       "this build at (x, y) with search radius radius (the solver's list and skin).");

    m.def("number_density", [](Arr x, Arr y, double re) {
        check_same(x, y, "number_density");
        PointSet ps;
        const std::size_t n = static_cast<std::size_t>(x.shape(0));
        build(ps, x.data(), y.data(), n, re);
        Arr out(static_cast<py::ssize_t>(n));
        std::vector<wcmps::PairTerm> pair_a(ps.nl.pair_capacity());
        wcmps::number_density(1, ps.nl, x.data(), y.data(), 0, n, re, out.mutable_data(), pair_a.data(), nullptr, all);
        return out;
    }, py::arg("x"), py::arg("y"), py::arg("re"));

    m.def("gradient", [](Arr x, Arr y, Arr f, double re, double n0) {
        check_same(x, y, "gradient");
        check_same(x, f, "gradient");
        PointSet ps;
        const std::size_t n = static_cast<std::size_t>(x.shape(0));
        build(ps, x.data(), y.data(), n, re);
        Arr gx(static_cast<py::ssize_t>(n)), gy(static_cast<py::ssize_t>(n));
        wcmps::gradient(1, ps.nl, x.data(), y.data(), f.data(), n, re, n0, gx.mutable_data(), gy.mutable_data(), all);
        return py::make_tuple(gx, gy);
    }, py::arg("x"), py::arg("y"), py::arg("f"), py::arg("re"), py::arg("n0"));

    m.def("laplacian", [](Arr x, Arr y, Arr f, double re, double n0, double lam) {
        check_same(x, y, "laplacian");
        check_same(x, f, "laplacian");
        PointSet ps;
        const std::size_t n = static_cast<std::size_t>(x.shape(0));
        build(ps, x.data(), y.data(), n, re);
        Arr out(static_cast<py::ssize_t>(n));
        wcmps::laplacian(1, ps.nl, x.data(), y.data(), f.data(), n, re, n0, lam, out.mutable_data(), all);
        return out;
    }, py::arg("x"), py::arg("y"), py::arg("f"), py::arg("re"), py::arg("n0"), py::arg("lam"));

    m.def("pressure_gradient", [](Arr x, Arr y, Arr p, double re, double n0, double rho, int variant) {
        check_same(x, y, "pressure_gradient");
        check_same(x, p, "pressure_gradient");
        if (variant < 0 || variant > 2) throw std::invalid_argument("unknown gradient variant");
        PointSet ps;
        const std::size_t n = static_cast<std::size_t>(x.shape(0));
        build(ps, x.data(), y.data(), n, re);
        Arr ax(static_cast<py::ssize_t>(n)), ay(static_cast<py::ssize_t>(n));
        std::vector<double> nd(n);
        std::vector<wcmps::PairTerm> pair_a(ps.nl.pair_capacity());  // the pair terms W / r^2 first
        std::vector<std::int32_t> live(n);  // and the row cuts, as the solver passes them
        wcmps::number_density(1, ps.nl, x.data(), y.data(), 0, n, re, nd.data(), pair_a.data(), live.data(), all);
        wcmps::pressure_acceleration(1, ps.nl, x.data(), y.data(), p.data(), pair_a.data(), live.data(), 0, n, n0, rho,
                                     static_cast<wcmps::PressureGradient>(variant), ax.mutable_data(),
                                     ay.mutable_data(), all);
        return py::make_tuple(ax, ay);
    }, py::arg("x"), py::arg("y"), py::arg("p"), py::arg("re"), py::arg("n0"), py::arg("rho"), py::arg("variant"),
       "-(1/rho) grad p by the chosen variant (0 standard, 1 min, 2 symmetric).");
}

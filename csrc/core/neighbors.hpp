// Cell-linked neighbour search producing a compact Verlet list.
//
// The grid covers a fixed box with square cells of side h >= search radius. Build is a
// counting sort (deterministic, O(N)); each row of the list is filled by one thread from
// the 3x3 surrounding cells in a fixed order, so the list is independent of the thread
// count. Storage is allocated by reserve() and never inside the time loop.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "parallel.hpp"

namespace wcmps {

class CellGrid {
  public:
    // The cells of a box: one home for the arithmetic configure() runs and the memory
    // estimate and the Python-side check read.
    struct Shape {
        double h = 0.0, inv_h = 0.0;  // the cell side and its inverse
        double fx = 0.0, fy = 0.0;    // cells along x and y (as doubles: a huge box must not wrap)
    };
    static constexpr double kMaxCells = 2.0e8;  // configure() refuses a box with more

    static Shape shape(double xmin, double ymin, double xmax, double ymax, double h) noexcept {
        Shape s;
        // A hair wider than the radius: floor((x - x0) / h) rounding must never put two
        // points closer than the radius two cells apart (the 3x3 search would miss them).
        s.h = h * (1.0 + 1e-9);
        s.inv_h = 1.0 / s.h;
        s.fx = std::ceil((xmax - xmin) * s.inv_h) + 1.0;
        s.fy = std::ceil((ymax - ymin) * s.inv_h) + 1.0;
        return s;
    }
    static bool accepts(const Shape& s) noexcept { return s.fx >= 1.0 && s.fy >= 1.0 && s.fx * s.fy <= kMaxCells; }
    // cells of a box with cell size h (NaN or inf for a box with no valid extent)
    static double cell_count(double xmin, double ymin, double xmax, double ymax, double h) noexcept {
        const Shape s = shape(xmin, ymin, xmax, ymax, h);
        return s.fx * s.fy;
    }

    void configure(double xmin, double ymin, double xmax, double ymax, double h) {
        const Shape s = shape(xmin, ymin, xmax, ymax, h);
        if (!accepts(s))
            throw std::invalid_argument("neighbour grid too large or invalid: shrink the domain box or raise the spacing");
        h_ = s.h;
        inv_h_ = s.inv_h;
        x0_ = xmin;
        y0_ = ymin;
        nx_ = static_cast<int>(s.fx);
        ny_ = static_cast<int>(s.fy);
        cell_start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
    }

    void reserve(std::size_t capacity) {
        cell_of_.resize(capacity);
        sorted_.resize(capacity);
    }
    // bytes reserve() takes per point (the cells themselves: cell_bytes)
    static constexpr std::size_t slot_bytes() noexcept { return sizeof(int) + sizeof(std::int32_t); }
    // bytes configure() takes for the cells of a box with cell size h (0 for a box it refuses)
    static double cell_bytes(double xmin, double ymin, double xmax, double ymax, double h) noexcept {
        const Shape s = shape(xmin, ymin, xmax, ymax, h);
        return accepts(s) ? (s.fx * s.fy + 1.0) * sizeof(std::int32_t) : 0.0;
    }

    int nx() const noexcept { return nx_; }
    int ny() const noexcept { return ny_; }
    double cell_size() const noexcept { return h_; }

    // Cell index of a point, clamped into the grid (points outside the box are caught
    // by the divergence guard; clamping keeps the search memory-safe meanwhile).
    int cell_index(double x, double y) const noexcept {
        // clamp in double before the cast: NaN or huge coordinates (a diverging step, caught
        // by the guard afterwards) must not reach an out-of-range float-to-int conversion
        double fx = std::floor((x - x0_) * inv_h_), fy = std::floor((y - y0_) * inv_h_);
        fx = (fx >= 0.0) ? std::min(fx, static_cast<double>(nx_ - 1)) : 0.0;
        fy = (fy >= 0.0) ? std::min(fy, static_cast<double>(ny_ - 1)) : 0.0;
        return static_cast<int>(fy) * nx_ + static_cast<int>(fx);
    }

    // Bin points [0, n) with a stable counting sort.
    void bin(const double* x, const double* y, std::size_t n) {
        std::fill(cell_start_.begin(), cell_start_.end(), 0);
        for (std::size_t i = 0; i < n; ++i) {
            const int c = cell_index(x[i], y[i]);
            cell_of_[i] = c;
            ++cell_start_[static_cast<std::size_t>(c) + 1];
        }
        for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
        // scatter with a running cursor per cell (reuse cell_start shifted by one)
        cursor_.assign(cell_start_.begin(), cell_start_.end() - 1);
        for (std::size_t i = 0; i < n; ++i) {
            sorted_[static_cast<std::size_t>(cursor_[cell_of_[i]]++)] = static_cast<std::int32_t>(i);
        }
    }

    int cell_x(int c) const noexcept { return c % nx_; }
    int cell_y(int c) const noexcept { return c / nx_; }
    std::int32_t begin(int c) const noexcept { return cell_start_[static_cast<std::size_t>(c)]; }
    std::int32_t end(int c) const noexcept { return cell_start_[static_cast<std::size_t>(c) + 1]; }
    std::int32_t sorted(std::int32_t k) const noexcept { return sorted_[static_cast<std::size_t>(k)]; }
    int cell_of(std::size_t i) const noexcept { return cell_of_[i]; }

  private:
    double h_ = 1.0, inv_h_ = 1.0, x0_ = 0.0, y0_ = 0.0;
    int nx_ = 1, ny_ = 1;
    std::vector<std::int32_t> cell_start_;
    std::vector<std::int32_t> cursor_;
    std::vector<int> cell_of_;
    std::vector<std::int32_t> sorted_;
};

// Compact (CSR) neighbour list: row i holds count(i) indices j != i with r_ij < radius,
// ordered by distance level (bucket_row), stored back to back (row(i) = index +
// offset(i)). The build fills a fixed-stride scratch
// list row by row (one thread per row, 3x3 cells in a fixed order), then packs it; the
// pair loops then stream only the entries they use (at 320k particles the padded rows
// cost two cache lines per row instead of about one). Both buffers are allocated by
// reserve(), never in the time loop.
class NeighborList {
  public:
    static constexpr int kLevels = 8;  // distance levels of a row (see prefix())
    void reserve(std::size_t capacity, int stride) {
        if (stride < 1 || stride > 65535) throw std::invalid_argument("neighbour list stride out of range (1 to 65535)");
        stride_ = stride;
        count_.assign(capacity, 0);
        offset_.assign(capacity + 1, 0);
        scratch_.assign(capacity * static_cast<std::size_t>(stride), 0);
        index_.assign(capacity * static_cast<std::size_t>(stride), 0);
        levels_.assign(capacity * kLevels, 0);
    }
    // bytes reserve() takes per row of `stride` entries
    static constexpr std::size_t slot_bytes(int stride) noexcept {
        return sizeof(int) + sizeof(std::size_t) + 2 * sizeof(std::int32_t) * static_cast<std::size_t>(stride) +
               sizeof(std::uint16_t) * kLevels;
    }
    int stride() const noexcept { return stride_; }
    int count(std::size_t i) const noexcept { return count_[i]; }
    const std::int32_t* row(std::size_t i) const noexcept { return index_.data() + offset_[i]; }
    std::size_t offset(std::size_t i) const noexcept { return offset_[i]; }  // first entry of row i
    std::size_t pair_capacity() const noexcept { return index_.size(); }

    // Build rows for points [0, n) (x, y) where want_row(i) is true; rows of the others
    // are emptied. Returns the number of rows that overflowed the stride (0 on success).
    // inner: the interaction radius re within the search radius (radius - inner: the skin),
    // for prefix(); inner = radius for a list without a skin.
    template <class WantRow>
    std::size_t build(int nthreads, const CellGrid& grid, const double* x, const double* y, std::size_t n,
                      double radius, double inner, WantRow want_row) {
        level_step_ = inner < radius ? (radius - inner) / (kLevels - 1) : 0.0;
        double r2l[kLevels - 1];  // squared level radii, a hair generous against rounding
        for (int m = 0; m < kLevels - 1; ++m) {
            const double rl = inner + m * level_step_;
            r2l[m] = rl * rl * (1.0 + 1e-9);
        }
        const double r2max = radius * radius;
        const long long nn = static_cast<long long>(n);
        std::size_t overflow = 0;
        WCMPS_OMP_FOR_SUM(nthreads, overflow)
        for (long long ii = 0; ii < nn; ++ii) {
            const std::size_t i = static_cast<std::size_t>(ii);
            int cnt = 0;
            if (want_row(i)) {
                const int c = grid.cell_of(i);
                const int cx = grid.cell_x(c), cy = grid.cell_y(c);
                std::int32_t* out = scratch_.data() + i * static_cast<std::size_t>(stride_);
                const double xi = x[i], yi = y[i];
                double key[kSortCap];  // r^2 of the first kSortCap entries, for bucket_row
                for (int oy = -1; oy <= 1; ++oy) {
                    const int yy = cy + oy;
                    if (yy < 0 || yy >= grid.ny()) continue;
                    for (int ox = -1; ox <= 1; ++ox) {
                        const int xx = cx + ox;
                        if (xx < 0 || xx >= grid.nx()) continue;
                        const int cc = yy * grid.nx() + xx;
                        for (std::int32_t k = grid.begin(cc); k < grid.end(cc); ++k) {
                            const std::int32_t j = grid.sorted(k);
                            if (static_cast<std::size_t>(j) == i) continue;
                            const double dx = x[j] - xi, dy = y[j] - yi;
                            const double d2 = dx * dx + dy * dy;
                            if (d2 < r2max) {
                                if (cnt < stride_) out[cnt] = j;
                                if (cnt < kSortCap) key[cnt] = d2;
                                ++cnt;
                            }
                        }
                    }
                }
                if (cnt > stride_) {
                    ++overflow;
                    cnt = stride_;
                }
                std::uint16_t* lev = levels_.data() + i * kLevels;
                if (cnt <= kSortCap && level_step_ > 0.0) {
                    bucket_row(out, key, cnt, r2l, lev);
                } else {  // no skin, or a row too long to bucket: whole rows at every level
                    std::fill(lev, lev + kLevels, static_cast<std::uint16_t>(std::min(cnt, 65535)));
                }
            } else {
                std::fill(levels_.data() + i * kLevels, levels_.data() + (i + 1) * kLevels, std::uint16_t(0));
            }
            count_[i] = cnt;
        }
        // pack: offsets by a prefix sum, then each row copied to its place
        offset_[0] = 0;
        for (std::size_t i = 0; i < n; ++i) offset_[i + 1] = offset_[i] + static_cast<std::size_t>(count_[i]);
        WCMPS_OMP_FOR(nthreads)
        for (long long ii = 0; ii < nn; ++ii) {
            const std::size_t i = static_cast<std::size_t>(ii);
            const std::int32_t* src = scratch_.data() + i * static_cast<std::size_t>(stride_);
            std::copy(src, src + count_[i], index_.data() + offset_[i]);
        }
        return overflow;
    }

    // The leading entries of row i that a pair loop needs when every particle moved at most
    // d since the build: a pair now within re (= inner) was within re + 2 d then, and rows
    // are ordered by distance level (bucket_row), so the entries past the levels up to
    // re + 2 d contribute nothing (W = 0). reach = 2 d, rounded up to the next level;
    // reach >= the skin (or no skin): the whole row.
    int prefix(std::size_t i, double reach) const noexcept {
        const int m = level_step_ > 0.0 && reach < (kLevels - 1) * level_step_
                          ? static_cast<int>(std::ceil(reach / level_step_)) : kLevels - 1;
        return levels_[i * kLevels + static_cast<std::size_t>(m)];
    }

  private:
    // Rows are ordered by distance level at the build (within a level, the scan order), so
    // that the pair loops need only a prefix of each row (prefix()): level 0 holds the
    // entries within inner (re), level m those within inner + m * level_step_, level
    // kLevels - 1 the rest of the skin; lev[m] = the entries of levels 0..m. A counting sort
    // over kLevels buckets: rows are short (about 20 entries at re/l0 = 2.1). Rows longer than
    // kSortCap (re/l0 above about 5) stay whole at every level: the order is a speed matter.
    static constexpr int kSortCap = 256;
    static void bucket_row(std::int32_t* idx, const double* key, int cnt, const double* r2l,
                           std::uint16_t* lev) noexcept {
        std::int8_t b[kSortCap];
        std::int32_t tmp[kSortCap];
        int start[kLevels + 1] = {0};
        for (int k = 0; k < cnt; ++k) {
            int m = 0;
            for (int l = 0; l < kLevels - 1; ++l) m += key[k] >= r2l[l] ? 1 : 0;
            b[k] = static_cast<std::int8_t>(m);
            ++start[m + 1];
            tmp[k] = idx[k];
        }
        for (int m = 0; m < kLevels; ++m) {
            start[m + 1] += start[m];
            lev[m] = static_cast<std::uint16_t>(start[m + 1]);
        }
        for (int k = 0; k < cnt; ++k) idx[start[b[k]]++] = tmp[k];
    }

    int stride_ = 0;
    std::vector<int> count_;
    std::vector<std::size_t> offset_;
    std::vector<std::int32_t> scratch_;
    std::vector<std::int32_t> index_;
    std::vector<std::uint16_t> levels_;  // per row, kLevels prefix lengths (prefix())
    double level_step_ = 0.0;
};

}  // namespace wcmps

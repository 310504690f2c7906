// OpenMP helpers with a serial fallback. All parallel loops use a static schedule over
// particle rows with an explicit team size, each row written by one thread only, so
// results are deterministic for a fixed thread count (in fact independent of it, except
// for the order of max-reductions, which are exact).
#pragma once

// WCMPS_SIMD(clauses): vectorise a neighbour loop with the given reductions. The lane
// split is fixed at compile time, so sums are reproducible run to run and independent of
// the thread count (they differ from a strictly sequential sum in the last bits).
#define WCMPS_PRAGMA(x) _Pragma(#x)
#define WCMPS_SIMD(clauses) WCMPS_PRAGMA(omp simd clauses)

#if defined(WCMPS_HAVE_OPENMP)
#include <omp.h>
#define WCMPS_OMP_FOR(nt) WCMPS_PRAGMA(omp parallel for schedule(static) num_threads(nt))
#define WCMPS_OMP_FOR_SUM(nt, v) WCMPS_PRAGMA(omp parallel for schedule(static) num_threads(nt) reduction(+ : v))
#define WCMPS_OMP_FOR_MAX(nt, v) WCMPS_PRAGMA(omp parallel for schedule(static) num_threads(nt) reduction(max : v))
#define WCMPS_OMP_FOR_MAX_OR(nt, v, w) WCMPS_PRAGMA(omp parallel for schedule(static) num_threads(nt) reduction(max : v) reduction(| : w))
#else
// serial build: the team size is read and dropped, so a function whose only use of it is
// the pragma does not warn of an unused parameter (each macro stands before a for loop,
// where a statement is allowed)
#define WCMPS_OMP_FOR(nt) static_cast<void>(nt);
#define WCMPS_OMP_FOR_SUM(nt, v) static_cast<void>(nt);
#define WCMPS_OMP_FOR_MAX(nt, v) static_cast<void>(nt);
#define WCMPS_OMP_FOR_MAX_OR(nt, v, w) static_cast<void>(nt);
#endif

namespace wcmps {

inline int hardware_threads() noexcept {
#if defined(WCMPS_HAVE_OPENMP)
    return omp_get_num_procs();
#else
    return 1;
#endif
}

inline bool have_openmp() noexcept {
#if defined(WCMPS_HAVE_OPENMP)
    return true;
#else
    return false;
#endif
}

}  // namespace wcmps

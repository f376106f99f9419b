/* Reference explicit-Euler kernel of the Geyer-Herr muscle (gh2010 formulation, docs/model.md §1-§4),
 * written plainly in C over struct-of-arrays parameters; built with gcc -O3 by
 * benchmarks/kernel.py to give the ns-per-muscle-step figure that the Numba kernel is compared
 * with. The math is the same as myotendon.integrate.advance_euler (gh2010). */
#include <math.h>
#include <stddef.h>

static double f_l(double x, double w, double c) {
    double y = fabs((x - 1.0) / w);
    return exp(c * y * y * y);
}

static double f_v_inv(double y, double n, double k) {
    if (y <= 1.0) {
        if (y <= 0.0) return -1.0;
        return (y - 1.0) / (1.0 + k * y);
    }
    if (y <= n) return (y - 1.0) / (n - 1.0 - 7.56 * k * (y - n));
    return 1.0 + (y - n) / 100.0;
}

static double v_ce(const double *p, size_t n, size_t i, double a, double l_mtu, double l_ce) {
    /* rows: f_max l_opt l_slack v_max w c n k eps_ref eps_pe eps_be tau tau_deact */
    double l_opt = p[1 * n + i], l_slack = p[2 * n + i], w = p[4 * n + i];
    double x = l_ce / l_opt;
    double fl = f_l(x, w, p[5 * n + i]);
    double fpe = 0.0, fbe = 0.0, fse = 0.0;
    if (x > 1.0) { double d = (x - 1.0) / p[9 * n + i]; fpe = d * d; }
    double b = x - (1.0 - w);
    if (b < 0.0) { b /= p[10 * n + i]; fbe = b * b; }
    double eps = (l_mtu - l_ce - l_slack) / l_slack;
    if (eps > 0.0) { double e = eps / p[8 * n + i]; fse = e * e; }
    double den = a * fl + fpe;
    if (den < 1e-12) den = 1e-12;
    return p[3 * n + i] * l_opt * f_v_inv((fse + fbe) / den, p[6 * n + i], p[7 * n + i]);
}

/* Advance n muscles n_steps explicit-Euler steps at held l_mtu and u. */
void euler_run(const double *p, size_t n, double dt, const double *l_mtu, const double *u,
               double *a, double *l_ce, double *v, long n_steps) {
    for (long k = 0; k < n_steps; ++k) {
        for (size_t i = 0; i < n; ++i) {
            double tau = u[i] >= a[i] ? p[11 * n + i] : p[12 * n + i];
            double a_new = a[i] + dt * (u[i] - a[i]) / tau;
            if (a_new < 0.0) a_new = 0.0;  /* as advance_euler: a stays in [0, 1] */
            if (a_new > 1.0) a_new = 1.0;
            double l_new = l_ce[i] + dt * v[i];
            double floor_ = 1e-9 * p[1 * n + i];
            if (l_new < floor_) l_new = floor_;
            a[i] = a_new;
            l_ce[i] = l_new;
            v[i] = v_ce(p, n, i, a_new, l_mtu[i], l_new);
        }
    }
}

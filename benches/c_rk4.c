/* A hand-written C RK4 of frw's model, the baseline `benches/scale.py` times
 * `frw run --no-log` against: the 7-DOF half vehicle of docs/model.md in physical mode, the
 * quadratic wheel law with unilateral contact, on a road profile read between its
 * samples by linear interpolation, at constant speed. No metrics, no output but the
 * final state (so that the compiler keeps the work), which the script checks against
 * frw's.
 *
 *   cc -O2 -o c_rk4 benches/c_rk4.c
 *   ./c_rk4 case.bin      (written by benches/scale.py)
 *
 * case.bin, little-endian float64: mb, I, then per station (5 each) mw, ks, cs, cw, l,
 * W (static load), delta0, then k1, k2, v, dt, steps, x0 (hull centre of mass on the
 * road at t = 0), road x_start, road dx, road n, then the n road samples.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define S 5
#define DOF 7
#define N 14

static double mb, inertia, mw[S], ks[S], cs[S], cw[S], l[S], w0[S], d0[S], k1, k2, v;
static double rx0, rdx, *rz;
static long rn;

/* Road elevation and slope at x, as frw's Profile::eval. */
static void road(double x, double *z, double *slope) {
    double u = (x - rx0) / rdx;
    long last = rn - 1;
    if (u <= 0.0) { *z = rz[0]; *slope = 0.0; return; }
    long k = (long)u;
    if (k >= last) { *z = rz[last]; *slope = 0.0; return; }
    double f = u - (double)k, a = rz[k], b = rz[k + 1];
    *z = a + f * (b - a);
    *slope = (b - a) / rdx;
}

static double x0;

static void rhs(double t, const double *y, double *dy) {
    double x = x0 + v * t, fb = 0.0, mm = 0.0;
    for (int i = 0; i < S; i++) {
        double zr, slope;
        road(x + l[i], &zr, &slope);
        double vr = v * slope;
        double zw = y[2 + i], vw = y[DOF + 2 + i];
        double defl = zw - y[0] - l[i] * y[1];
        double rate = vw - y[DOF] - l[i] * y[DOF + 1];
        double fs = ks[i] * defl + cs[i] * rate;
        double delta = d0[i] + zr - zw;
        double f = k1 * delta + k2 * delta * fabs(delta) + cw[i] * (vr - vw);
        double fc = (delta > 0.0 && f > 0.0) ? f : 0.0;
        fb += fs;
        mm += l[i] * fs;
        dy[2 + i] = vw;
        dy[DOF + 2 + i] = (fc - w0[i] - fs) / mw[i];
    }
    dy[0] = y[DOF];
    dy[1] = y[DOF + 1];
    dy[DOF] = fb / mb;
    dy[DOF + 1] = mm / inertia;
}

int main(int argc, char **argv) {
    if (argc != 2) { fprintf(stderr, "usage: c_rk4 case.bin\n"); return 2; }
    FILE *fp = fopen(argv[1], "rb");
    if (!fp) { perror(argv[1]); return 1; }
    double head[2 + 7 * S + 9];
    if (fread(head, sizeof(double), 2 + 7 * S + 9, fp) != 2 + 7 * S + 9) { fprintf(stderr, "short file\n"); return 1; }
    int p = 0;
    mb = head[p++]; inertia = head[p++];
    double *per[7] = {mw, ks, cs, cw, l, w0, d0};
    for (int a = 0; a < 7; a++) for (int i = 0; i < S; i++) per[a][i] = head[p++];
    k1 = head[p++]; k2 = head[p++]; v = head[p++];
    double dt = head[p++];
    long steps = (long)head[p++];
    x0 = head[p++]; rx0 = head[p++]; rdx = head[p++]; rn = (long)head[p++];
    rz = malloc(sizeof(double) * rn);
    if (!rz || fread(rz, sizeof(double), rn, fp) != (size_t)rn) { fprintf(stderr, "short road\n"); return 1; }
    fclose(fp);

    double y[N] = {0}, k1v[N], k2v[N], k3v[N], k4v[N], tmp[N];
    for (long s = 0; s < steps; s++) {
        double t = (double)s * dt;
        rhs(t, y, k1v);
        for (int i = 0; i < N; i++) tmp[i] = y[i] + 0.5 * dt * k1v[i];
        rhs(t + 0.5 * dt, tmp, k2v);
        for (int i = 0; i < N; i++) tmp[i] = y[i] + 0.5 * dt * k2v[i];
        rhs(t + 0.5 * dt, tmp, k3v);
        for (int i = 0; i < N; i++) tmp[i] = y[i] + dt * k3v[i];
        rhs(t + dt, tmp, k4v);
        for (int i = 0; i < N; i++) y[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    }
    for (int i = 0; i < N; i++) printf("%.17g%c", y[i], i + 1 < N ? ' ' : '\n');
    free(rz);
    return 0;
}

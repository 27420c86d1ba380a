/* A plain C transcription of telepass's kernel on the paper scenario (Table I, Section VI),
 * TDPC preset `extended`: the same set-point, RK4 plant, P-F controller, balance (eq. 7-15),
 * damper (eq. 16) and per-sample metric sums as `telepass.simulate("paper", "extended")`.
 * It shows what the machine can do; benchmarks/bench_c.py compiles it, checks that its numbers
 * equal telepass's and compares the times in one run.
 *
 * Usage: paper_kernel REPEATS  -> prints "median_seconds q_m_end q_s_end H_end damper_energy"
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { N_PERIODS = 15000, N_SUB = 2, N_SIGNALS = 15 };
static const double RATE = 1000.0, M_M = 0.64, B_M = 3.4, M_S = 0.61, B_S = 11.0;
static const double K_H = 20.0, B_H = 4.0, AMP = 0.4, FREQ = 0.16, Q_W = -0.2, B_E = 0.0;
static const double KP = 4000.0, KV = 80.0, MU = 0.75, LAM = 0.5, ALPHA = 1000.0;
static const double SEG_START = 7.8, K_E0 = 450.0, K_E1 = 2000.0;

enum { N_STAGES = N_PERIODS * 2 * N_SUB + 1 };
static double out[N_SIGNALS][N_PERIODS + 1];
static double sp[2][N_STAGES]; /* set-point and rate at every half RK4 step, as telepass's */

static void setpoint_table(void) {
    double w = 2.0 * M_PI * FREQ;
    for (int i = 0; i < N_STAGES; i++) {
        double t = (double)i / (2 * N_SUB * RATE);
        sp[0][i] = AMP * sin(w * t);
        sp[1][i] = AMP * w * cos(w * t);
    }
}

static double wall(double t, double q, double v) {
    if (q >= Q_W) return 0.0;
    double K = t >= SEG_START ? K_E1 : K_E0;
    double F = K * (Q_W - q) - B_E * v;
    return F > 0.0 ? F : 0.0;
}

static void rates(double t, const double *s, double x_d, double xdot_d, double Fm, double Fs,
                  double *r) {
    double F_h = K_H * (x_d - s[0]) + B_H * (xdot_d - s[1]);
    double F_e = wall(t, s[2], s[3]);
    r[0] = s[1];
    r[1] = (F_h + Fm - B_M * s[1]) / M_M;
    r[2] = s[3];
    r[3] = (F_e + Fs - B_S * s[3]) / M_S;
    r[4] = Fm * s[1];
    r[5] = Fs * s[3];
    r[6] = F_h * s[1];
    r[7] = F_e * s[3];
}

static void rk4_period(int k, double *x, double Fm, double Fs) {
    double T = 1.0 / RATE, h = T / N_SUB, c = h / 6.0;
    for (int j = 0; j < N_SUB; j++) {
        int i0 = (k * N_SUB + j) * 2;
        double t = (k + (double)j / N_SUB) * T;
        double k1[8], k2[8], k3[8], k4[8], s[8];
        rates(t, x, sp[0][i0], sp[1][i0], Fm, Fs, k1);
        for (int i = 0; i < 4; i++) s[i] = x[i] + 0.5 * h * k1[i];
        rates(t + 0.5 * h, s, sp[0][i0 + 1], sp[1][i0 + 1], Fm, Fs, k2);
        for (int i = 0; i < 4; i++) s[i] = x[i] + 0.5 * h * k2[i];
        rates(t + 0.5 * h, s, sp[0][i0 + 1], sp[1][i0 + 1], Fm, Fs, k3);
        for (int i = 0; i < 4; i++) s[i] = x[i] + h * k3[i];
        rates(t + h, s, sp[0][i0 + 2], sp[1][i0 + 2], Fm, Fs, k4);
        for (int i = 0; i < 8; i++) x[i] += c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

static double run(double *damper_energy) {
    double T = 1.0 / RATE, scale = LAM / MU, d_max = M_M * RATE;
    double x[8] = {0};
    double H = 0.0, qm_prev = 0.0, qs_prev = 0.0, vm_prev = 0.0, vs_prev = 0.0;
    double Fm_held = 0.0, Fs_held = 0.0;
    setpoint_table();
    for (int k = 0; k <= N_PERIODS; k++) {
        double t = k / RATE, x_d = sp[0][k * 2 * N_SUB], xdot_d = sp[1][k * 2 * N_SUB];
        double q_m = x[0], v_m = x[1], q_s = x[2], v_s = x[3];
        double F_h = K_H * (x_d - q_m) + B_H * (xdot_d - v_m);
        double F_e = wall(t, q_s, v_s);
        double vm = k ? (q_m - qm_prev) * RATE : 0.0, vs = k ? (q_s - qs_prev) * RATE : 0.0;
        if (k > 0) {
            double dq_m = q_m - qm_prev, dq_s = q_s - qs_prev;
            double master = -Fm_held * dq_m + (0.5 * M_M * vm * vm - 0.5 * M_M * vm_prev * vm_prev);
            double slave = -Fs_held * dq_s + (0.5 * M_S * vs * vs - 0.5 * M_S * vs_prev * vs_prev);
            slave += B_S * dq_s * dq_s / T;  /* slave dissipation: always */
            double H_new = H + master + scale * slave;
            if (H_new < 0.0) H_new += B_M * dq_m * dq_m / T;  /* master: when negative */
            H = H_new;
        }
        double F_m = LAM * F_e;
        double F_s = KP * MU * q_m - KP * q_s - KV * vs;
        double d = H >= 0.0 ? 0.0 : (-ALPHA * H < d_max ? -ALPHA * H : d_max);
        double F_pas = -d * vm;
        out[0][k] = q_m; out[1][k] = q_s; out[2][k] = v_m; out[3][k] = v_s; out[4][k] = F_h;
        out[5][k] = F_m; out[6][k] = F_s; out[7][k] = F_e; out[8][k] = F_pas; out[9][k] = 0.0;
        out[10][k] = H; out[11][k] = x[4]; out[12][k] = x[5]; out[13][k] = x[6];
        out[14][k] = x[7];
        qm_prev = q_m; qs_prev = q_s; vm_prev = vm; vs_prev = vs;
        Fm_held = F_m + F_pas;
        Fs_held = F_s;
        if (k < N_PERIODS) rk4_period(k, x, Fm_held, Fs_held);
    }
    /* the run metrics' per-sample sums: damper energy, RMS of F_pas and of the tracking error */
    double energy = 0.0, f2 = 0.0, e2 = 0.0;
    for (int k = 0; k <= N_PERIODS; k++) {
        if (k < N_PERIODS) energy += -out[8][k] * (out[0][k + 1] - out[0][k]);
        f2 += out[8][k] * out[8][k];
        double e = MU * out[0][k] - out[1][k];
        e2 += e * e;
    }
    *damper_energy = energy;
    return f2 + e2;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    int repeats = argc > 1 ? atoi(argv[1]) : 30;
    double *times = malloc(sizeof(double) * (repeats > 0 ? repeats : 1)), energy = 0.0;
    volatile double sink = run(&energy); /* warm-up */
    for (int r = 0; r < repeats; r++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        sink += run(&energy);
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[r] = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
    }
    qsort(times, repeats, sizeof(double), cmp);
    printf("%.9g %.17g %.17g %.17g %.17g\n", times[repeats / 2], out[0][N_PERIODS],
           out[1][N_PERIODS], out[10][N_PERIODS], energy);
    free(times);
    return sink == 12345.0;
}

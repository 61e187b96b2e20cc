/* The C ABI's cost, from C: the `nominal` controller fed 4000 recorded closed-loop measurements (4 s,
 * NMPC samples included) through pmx_controller_step, one replay = 4000 steps after an untimed reset;
 * prints the median time per step over ROUNDS replays. crates/pm_capi/examples/step_replay.rs does the
 * same through the Rust AxisController::step it wraps; run the two in turn (benches/capi_overhead.sh).
 * Build: cc -O2 step_replay.c $(pkg-config --cflags --libs pm_axis) */
#define _POSIX_C_SOURCE 199309L
#include <pm_axis.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define N 4000
#define ROUNDS 61
#define DT 1e-3

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    int rounds = argc > 1 ? atoi(argv[1]) : ROUNDS;
    if (rounds < 1 || rounds > 10000) rounds = ROUNDS;
    static double meas[N][4];
    static double per_step[10000];
    pmx_config *c = NULL;
    pmx_controller *h = NULL;
    pmx_plant *p = NULL;
    char err[256];
    if (pmx_config_builtin("nominal", &c, err, sizeof err) != PMX_OK ||
        pmx_controller_new(c, &h, err, sizeof err) != PMX_OK || pmx_plant_new(c, &p, err, sizeof err) != PMX_OK) {
        fprintf(stderr, "step_replay: %s\n", err);
        return 1;
    }
    double s[PMX_STATE_LEN], u[2];
    pmx_controller_start_state(h, s, PMX_STATE_LEN);
    pmx_plant_set_state(p, s, PMX_STATE_LEN);
    pmx_controller_reset(h, s);
    for (int k = 0; k < N; k++) { /* the closed loop, recorded */
        pmx_plant_state(p, s, PMX_STATE_LEN);
        for (int i = 0; i < 4; i++) meas[k][i] = s[i];
        if (pmx_controller_step(h, k * DT, meas[k], u) != PMX_OK) return 1;
        pmx_plant_step(p, u[0], u[1], DT);
    }
    double sink = 0.0;
    for (int r = 0; r < rounds; r++) {
        pmx_controller_reset(h, meas[0]);
        double t0 = now();
        for (int k = 0; k < N; k++) {
            pmx_controller_step(h, k * DT, meas[k], u);
            sink += u[0];
        }
        per_step[r] = (now() - t0) / N;
    }
    qsort(per_step, (size_t)rounds, sizeof per_step[0], by_value);
    printf("pmx_controller_step from C: median %.1f ns per step over %d replays of %d steps (checksum %.6g)\n",
           1e9 * per_step[rounds / 2], rounds, N, sink);
    pmx_plant_free(p);
    pmx_controller_free(h);
    pmx_config_free(c);
    return 0;
}

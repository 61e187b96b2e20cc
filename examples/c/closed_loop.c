/* The rig scenario in C through libpm_axis: the scenario from its TOML text, the simulated rig (truth
 * plant, sensors with noise, measuring chain) and the supervisor around the cascade on the paper's
 * trajectory, stepped every inner sample for the scenario's duration. Prints the metrics (max |e_x|,
 * RMS e_x, max |e_p|: deterministic, the same as `pm-axis simulate`) and the supervisor's step time.
 *
 * Usage: closed_loop [FILE.toml | --builtin NAME]   (default: the TOML text below) */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <pm_axis.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char RIG_TOML[] =
    "# the rig scenario with its supervisor\n"
    "base = \"rig\"\n"
    "[supervisor]\n"
    "enabled = true\n";

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) *len = (size_t)n;
    return buf;
}

int main(int argc, char **argv) {
    char err[512];
    pmx_config *cfg = NULL;
    pmx_status s;
    if (pmx_abi_version() != PMX_ABI_VERSION) {
        fprintf(stderr, "libpm_axis ABI %u, header %d\n", pmx_abi_version(), PMX_ABI_VERSION);
        return 1;
    }
    if (argc == 3 && strcmp(argv[1], "--builtin") == 0) {
        s = pmx_config_builtin(argv[2], &cfg, err, sizeof err);
    } else if (argc == 2) {
        size_t len = 0;
        char *text = read_file(argv[1], &len);
        if (!text) {
            fprintf(stderr, "cannot read %s\n", argv[1]);
            return 1;
        }
        s = pmx_config_from_toml(text, len, &cfg, err, sizeof err);
        free(text);
    } else {
        s = pmx_config_from_toml(RIG_TOML, strlen(RIG_TOML), &cfg, err, sizeof err);
    }
    if (s != PMX_OK) {
        fprintf(stderr, "scenario: %s (status %d)\n", err, (int)s);
        return 1;
    }

    pmx_rig *rig = NULL;
    pmx_supervisor *sup = NULL;
    if (pmx_rig_new(cfg, &rig, err, sizeof err) != PMX_OK ||
        pmx_supervisor_new(cfg, &sup, err, sizeof err) != PMX_OK) {
        fprintf(stderr, "start-up: %s\n", err);
        return 1;
    }
    const double dt = pmx_config_inner_sample_time(cfg);
    const size_t n = pmx_config_sample_count(cfg);
    double *step_ns = malloc(n * sizeof *step_ns);
    double y[PMX_MEASUREMENT_LEN], u[PMX_COMMAND_LEN] = {0.0, 0.0};
    int rc = 0;

    /* Start-up: the first measurement resets the supervisor at t = 0. */
    if (!step_ns || pmx_rig_measure(rig, y) != PMX_OK || pmx_supervisor_reset(sup, y) != PMX_OK) {
        pmx_supervisor_last_error(sup, err, sizeof err);
        fprintf(stderr, "reset: %s\n", err);
        return 1;
    }
    /* The periodic task: measure, step, apply. */
    for (size_t k = 0; k < n; ++k) {
        const double t = (double)k * dt;
        if (pmx_rig_measure(rig, y) != PMX_OK) { rc = 1; break; }
        const double t0 = now_ns();
        s = pmx_supervisor_step(sup, t, y, u);
        step_ns[k] = now_ns() - t0;
        if (s != PMX_OK) {
            pmx_supervisor_last_error(sup, err, sizeof err);
            fprintf(stderr, "step at t = %g: %s\n", t, err);
            rc = 1;
            break;
        }
        if (pmx_rig_advance(rig, u) != PMX_OK) {
            pmx_rig_last_error(rig, err, sizeof err);
            fprintf(stderr, "advance at t = %g: %s\n", t, err);
            rc = 1;
            break;
        }
    }

    pmx_metrics m;
    m.size = sizeof m;
    pmx_supervisor_report r;
    r.size = sizeof r;
    if (rc == 0 && pmx_rig_metrics(rig, &m) == PMX_OK && pmx_supervisor_status(sup, &r) == PMX_OK) {
        qsort(step_ns, n, sizeof *step_ns, cmp_double);
        printf("libpm_axis %s, %zu samples of %g s\n", pmx_version(), n, dt);
        printf("max |e_x| = %.17g mm\n", m.max_abs_ex_mm);
        printf("rms e_x = %.17g mm\n", m.rms_ex_mm);
        printf("max |e_p| = %.17g bar\n", m.max_abs_ep_bar);
        printf("supervisor level max = %d, non_finite = %llu\n", (int)r.level_max,
               (unsigned long long)r.counts[3]);
        printf("step time: median %.3f us, max %.3f us\n", step_ns[n / 2] * 1e-3, step_ns[n - 1] * 1e-3);
    } else {
        rc = 1;
    }
    /* Stop: free everything (free(NULL) is a no-op). */
    free(step_ns);
    pmx_supervisor_free(sup);
    pmx_rig_free(rig);
    pmx_config_free(cfg);
    return rc;
}

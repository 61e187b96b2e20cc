/* The whole loop from C: the supervisor in pmx_runner (fixed period on absolute deadlines, SCHED_FIFO
 * when allowed, the safe stop on Ctrl-C) against a pmx_io driver, here the built-in simulated rig; the
 * run recorded to MCAP (the same topics as `pm-axis run --record`), the program's own tracking error
 * logged from the runner's status and the controller's reference, the learned model saved as a scenario.
 * With --udp HOST:PORT the driver is the rig of a `pm-axis rig-server` in another process (docs/udp.md).
 *
 * With --live HOST:PORT, Foxglove or Lichtblick can watch the run (docs/runner.md).
 *
 * Usage: runner [--realtime | --udp HOST:PORT] [--seconds S] [--record FILE.mcap] [--live HOST:PORT]
 *               [--save-model FILE.toml]
 * Unpaced (the default) the loop runs as fast as the rig allows and reproduces `pm-axis simulate`;
 * with --realtime it keeps to the wall clock and the program polls the status every 50 ms. */
#define _POSIX_C_SOURCE 199309L /* nanosleep, sigaction */
#include <pm_axis.h>

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char LEARN_TOML[] =
    "# the rig with its supervisor, learning the rig's force map and friction\n"
    "base = \"rig\"\n"
    "[supervisor]\n"
    "enabled = true\n"
    "[controller.learning]\n"
    "enabled = true\n";

static pmx_runner *volatile running_runner = NULL;

static void on_signal(int sig) {
    (void)sig;
    pmx_runner_stop(running_runner); /* one atomic store: safe in a signal handler */
}

static int fail(const char *what, const char *msg) {
    fprintf(stderr, "runner: %s: %s\n", what, msg);
    return 1;
}

int main(int argc, char **argv) {
    int realtime = 0;
    double seconds = 3.0;
    const char *record = NULL, *save_model = NULL, *udp = NULL, *live = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--realtime") == 0) {
            realtime = 1;
        } else if (strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
            seconds = atof(argv[++i]);
        } else if (strcmp(argv[i], "--record") == 0 && i + 1 < argc) {
            record = argv[++i];
        } else if (strcmp(argv[i], "--udp") == 0 && i + 1 < argc) {
            udp = argv[++i];
        } else if (strcmp(argv[i], "--live") == 0 && i + 1 < argc) {
            live = argv[++i];
        } else if (strcmp(argv[i], "--save-model") == 0 && i + 1 < argc) {
            save_model = argv[++i];
        } else {
            fprintf(stderr, "usage: runner [--realtime | --udp HOST:PORT] [--seconds S] [--record FILE.mcap] "
                            "[--live HOST:PORT] [--save-model FILE.toml]\n");
            return 2;
        }
    }
    char err[512];
    pmx_config *cfg = NULL;
    pmx_supervisor *sup = NULL;
    if (pmx_config_from_toml(LEARN_TOML, strlen(LEARN_TOML), &cfg, err, sizeof err) != PMX_OK)
        return fail("scenario", err);
    if (pmx_supervisor_new(cfg, &sup, err, sizeof err) != PMX_OK) return fail("supervisor", err);

    pmx_io io;
    if (udp) {
        char host[256];
        const char *colon = strrchr(udp, ':');
        const size_t n = colon ? (size_t)(colon - udp) : 0;
        if (!colon || n == 0 || n >= sizeof host) return fail("--udp", "must be HOST:PORT");
        memcpy(host, udp, n);
        host[n] = '\0';
        if (pmx_io_udp(host, (uint16_t)atoi(colon + 1), 2.0, &io, err, sizeof err) != PMX_OK) return fail("driver", err);
    } else if (pmx_io_sim_rig(cfg, realtime != 0, &io, err, sizeof err) != PMX_OK) {
        return fail("driver", err);
    }
    pmx_runner_options opt;
    pmx_runner_options_init(&opt, pmx_config_inner_sample_time(cfg));
    opt.record_path = record;
    opt.record_force = true;
    opt.record_scenario = LEARN_TOML;
    opt.record_meta = "program=examples/c/runner.c\n";
    opt.live = live; /* a Foxglove WebSocket live view of the run, NULL: none */
    pmx_runner *run = NULL;
    if (pmx_runner_new(NULL, sup, &io, &opt, &run, err, sizeof err) != PMX_OK) {
        io.close(io.user); /* refused: the driver is still ours */
        return fail("runner", err);
    }
    size_t need = 0;
    if (live && pmx_runner_live_address(run, err, sizeof err, &need) == PMX_OK)
        fprintf(stderr, "live view: ws://%s (Foxglove or Lichtblick: Open connection, Foxglove WebSocket)\n", err);
    running_runner = run;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    if (pmx_runner_start(run, seconds) != PMX_OK) {
        pmx_runner_last_error(run, err, sizeof err);
        fail("start", err);
        pmx_runner_free(run);
        pmx_supervisor_free(sup);
        pmx_config_free(cfg);
        return 1;
    }
    /* The program's own view while the loop runs: the tracking error from the status and the reference
     * (the supervisor handle was copied into the runner, so this one still knows the reference). */
    double max_ex = 0.0;
    int polls = 0;
    const struct timespec poll = {0, 50 * 1000 * 1000};
    while (pmx_runner_running(run)) {
        pmx_runner_report st;
        memset(&st, 0, sizeof st);
        st.size = sizeof st; /* versioned: the library fills what this header knows */
        double ref[4];
        if (pmx_runner_status(run, &st) == PMX_OK && st.cycles > 0 &&
            pmx_supervisor_reference(sup, st.t, ref) == PMX_OK) {
            const double ex_mm = (st.measurement[0] - ref[0]) * 1e3;
            if (st.t >= 0.5 && fabs(ex_mm) > max_ex) max_ex = fabs(ex_mm);
            if (realtime) printf("t = %6.3f s  x = %.4f m  x_d = %.4f m  e_x = %+.3f mm  level %u\n", st.t,
                                 st.measurement[0], ref[0], ex_mm, (unsigned)st.level);
            polls++;
        }
        nanosleep(&poll, NULL);
    }
    const pmx_status end = pmx_runner_wait(run);
    running_runner = NULL;
    if (end != PMX_OK) {
        pmx_runner_last_error(run, err, sizeof err);
        fprintf(stderr, "runner: the run ended with status %d: %s\n", (int)end, err);
    }
    pmx_runner_timing tm;
    memset(&tm, 0, sizeof tm);
    tm.size = sizeof tm;
    pmx_runner_stats(run, &tm);
    printf("cycles %llu, overruns %llu, compute p99 %.1f us, %s\n", (unsigned long long)tm.cycles,
           (unsigned long long)tm.overruns, tm.compute_us[1], tm.fifo ? "SCHED_FIFO" : "default policy");
    if (polls > 0) printf("largest |e_x| seen by the program after 0.5 s: %.3f mm (%d polls)\n", max_ex, polls);
    if (record) printf("recorded %s\n", record);

    if (save_model && end == PMX_OK) {
        size_t need = 0;
        char probe[1];
        if (pmx_runner_learned_toml(run, cfg, probe, sizeof probe, &need) == PMX_BUFFER_TOO_SMALL) {
            char *text = malloc(need + 1);
            FILE *f = fopen(save_model, "wb");
            if (text && f && pmx_runner_learned_toml(run, cfg, text, need + 1, &need) == PMX_OK &&
                fwrite(text, 1, need, f) == need) {
                printf("saved the learned model to %s\n", save_model);
            } else {
                fprintf(stderr, "runner: could not save the learned model to %s\n", save_model);
            }
            if (f) fclose(f);
            free(text);
        }
    }
    pmx_runner_free(run); /* closes the driver */
    pmx_supervisor_free(sup);
    pmx_config_free(cfg);
    return end == PMX_OK ? 0 : 1;
}

/* Bad input through the C ABI, from C, built with -Wall -Wextra -Werror and run plain and under
 * AddressSanitizer + UndefinedBehaviorSanitizer by .ci/run: NULL for every pointer argument of every
 * function, NaN and inf in every measurement entry, a time that goes backwards, malformed TOML, an unknown
 * key, an unknown built-in, error buffers of length 0 and 1, short arrays; for the runner a pmx_io with
 * NULL callbacks or a wrong version, a driver that returns errors or NaN, stop before start, double stop,
 * free while running. Each call must return its
 * status (and its message where there is one) without a crash; a rejected step changes nothing.
 * Exits 0 and prints the number of checks when every one holds. */
#include <pm_axis.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

static int checks = 0, failures = 0;

#define EXPECT(cond)                                                              \
    do {                                                                          \
        checks++;                                                                 \
        if (!(cond)) {                                                            \
            failures++;                                                           \
            fprintf(stderr, "bad_input.c:%d: expected %s\n", __LINE__, #cond);    \
        }                                                                         \
    } while (0)

static int contains(const char *text, const char *part) { return strstr(text, part) != NULL; }

/* A driver for the runner's checks: reads a fixed measurement (NaN from the 20th read when nan_from is
 * set), fails its read from fail_at on, counts its writes and closes. */
typedef struct {
    int reads, writes, closed, fail_at, nan_from;
    double last[2];
} driver;

static int32_t drv_read(void *user, double *m) {
    driver *d = (driver *)user;
    d->reads++;
    if (d->fail_at && d->reads >= d->fail_at) return PMX_SOLVER_FAILED;
    const double y[4] = {0.155, 0.0, 4e5, 4e5};
    for (int i = 0; i < 4; i++) m[i] = (d->nan_from && d->reads >= d->nan_from) ? NAN : y[i];
    return PMX_OK;
}

static int32_t drv_write(void *user, const double *c) {
    driver *d = (driver *)user;
    d->writes++;
    d->last[0] = c[0];
    d->last[1] = c[1];
    return PMX_OK;
}

static void drv_close(void *user) { ((driver *)user)->closed++; }

static pmx_io io_of(driver *d) {
    pmx_io io;
    memset(&io, 0, sizeof io);
    io.version = PMX_IO_VERSION;
    io.user = d;
    io.read = drv_read;
    io.write = drv_write;
    io.close = drv_close;
    return io;
}

int main(void) {
    char err[512];
    pmx_config *c = NULL;

    /* configs */
    EXPECT(pmx_config_builtin(NULL, &c, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_config_builtin("rig", NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_config_builtin("bogus", &c, err, sizeof err) == PMX_INVALID_INPUT && c == NULL);
    EXPECT(contains(err, "scenario: unknown built-in 'bogus'"));
    EXPECT(pmx_config_builtin("bogus", &c, NULL, 0) == PMX_INVALID_INPUT);
    EXPECT(pmx_config_builtin("bogus", &c, err, 0) == PMX_INVALID_INPUT);
    err[0] = 'x';
    EXPECT(pmx_config_builtin("bogus", &c, err, 1) == PMX_INVALID_INPUT && err[0] == '\0');
    EXPECT(pmx_config_from_toml(NULL, 3, &c, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_config_from_toml("a=1", 3, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
    const char *bad_toml = "[plant\nmass = ";
    EXPECT(pmx_config_from_toml(bad_toml, strlen(bad_toml), &c, err, sizeof err) == PMX_INVALID_INPUT);
    EXPECT(contains(err, "not valid TOML"));
    const char *unknown = "[plant]\nmas = 3.0\n";
    EXPECT(pmx_config_from_toml(unknown, strlen(unknown), &c, err, sizeof err) == PMX_INVALID_INPUT);
    EXPECT(contains(err, "plant.mas: unknown key (known: "));
    const char *range = "[plant.valve]\ntime_constant = -0.001\n";
    EXPECT(pmx_config_from_toml(range, strlen(range), &c, err, sizeof err) == PMX_INVALID_INPUT);
    EXPECT(strcmp(err, "plant.valve.time_constant: must be within [0, 1], got -0.001") == 0);
    EXPECT(isnan(pmx_config_inner_sample_time(NULL)));
    EXPECT(pmx_config_name(NULL, err, sizeof err) == 0);
    pmx_config_free(NULL);

    const char *rig = "base = \"rig\"\n";
    EXPECT(pmx_config_from_toml(rig, strlen(rig), &c, err, sizeof err) == PMX_OK && c != NULL);

    /* controller */
    pmx_controller *h = NULL;
    EXPECT(pmx_controller_new(NULL, &h, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_new(c, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_new(c, &h, err, sizeof err) == PMX_OK);
    double s[PMX_STATE_LEN], m[4], u[2] = {0.0, 0.0};
    EXPECT(pmx_controller_start_state(NULL, s, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_start_state(h, NULL, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_start_state(h, s, 1) == PMX_BUFFER_TOO_SMALL);
    EXPECT(pmx_controller_start_state(h, s, PMX_STATE_LEN) == PMX_OK);
    EXPECT(pmx_controller_reset(NULL, s) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_reset(h, NULL) == PMX_NULL_ARGUMENT);
    pmx_status before = pmx_controller_step(h, 0.0, s, u); /* before reset: a status, no crash */
    EXPECT(before == PMX_OK || before == PMX_INVALID_INPUT);
    EXPECT(pmx_controller_reset(h, s) == PMX_OK);
    EXPECT(pmx_controller_step(NULL, 0.0, s, u) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_step(h, 0.0, NULL, u) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_controller_step(h, 0.0, s, NULL) == PMX_NULL_ARGUMENT);
    const double bad[2] = {NAN, INFINITY};
    for (int i = 0; i < 4; i++) {
        for (int b = 0; b < 2; b++) {
            memcpy(m, s, sizeof m);
            m[i] = b ? -bad[b] : bad[b];
            u[0] = 7.0;
            u[1] = 7.0;
            EXPECT(pmx_controller_step(h, 0.0, m, u) == PMX_INVALID_INPUT);
            EXPECT(u[0] == 7.0 && u[1] == 7.0); /* nothing written */
            EXPECT(pmx_controller_last_error(h, err, sizeof err) > 0 && contains(err, "measurement"));
        }
    }
    EXPECT(pmx_controller_step(h, 0.0, s, u) == PMX_OK); /* the rejected steps changed nothing */
    EXPECT(pmx_controller_step(h, 1e-3, s, u) == PMX_OK);
    EXPECT(pmx_controller_step(h, 0.0, s, u) == PMX_INVALID_INPUT); /* t backwards */
    EXPECT(pmx_controller_step(h, NAN, s, u) == PMX_INVALID_INPUT);
    size_t need = pmx_controller_last_error(h, NULL, 0);
    EXPECT(need > 0 && pmx_controller_last_error(h, err, 1) == need && err[0] == '\0');
    EXPECT(pmx_controller_last_error(NULL, err, sizeof err) == 0 && err[0] == '\0');
    pmx_controller_free(NULL);
    pmx_controller_free(h);

    /* supervisor */
    pmx_supervisor *v = NULL;
    EXPECT(pmx_supervisor_new(NULL, &v, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_new(c, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_new(c, &v, err, sizeof err) == PMX_OK);
    EXPECT(pmx_supervisor_reset(NULL, s) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_reset(v, NULL) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_reset(v, s) == PMX_OK);
    EXPECT(pmx_supervisor_step(NULL, 0.0, s, u) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_step(v, 0.0, NULL, u) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_step(v, 0.0, s, NULL) == PMX_NULL_ARGUMENT);
    memcpy(m, s, sizeof m);
    m[2] = NAN; /* a faulty reading: the supervisor still commands, within [-1, 1] */
    EXPECT(pmx_supervisor_step(v, 0.0, m, u) == PMX_OK && fabs(u[0]) <= 1.0 && fabs(u[1]) <= 1.0);
    EXPECT(pmx_supervisor_step(v, -1.0, s, u) == PMX_INVALID_INPUT);
    EXPECT(pmx_supervisor_reset_fault(NULL) == PMX_NULL_ARGUMENT);
    pmx_supervisor_report rep;
    memset(&rep, 0, sizeof rep);
    rep.size = sizeof rep;
    EXPECT(pmx_supervisor_status(NULL, &rep) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_status(v, NULL) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_supervisor_status(v, &rep) == PMX_OK);
    rep.size = 1; /* an out-struct smaller than its size field */
    EXPECT(pmx_supervisor_status(v, &rep) != PMX_OK);
    EXPECT(pmx_reason_name(-1) != NULL && pmx_reason_name(100000) != NULL);
    EXPECT(pmx_safe_action_name(-1) != NULL);
    EXPECT(pmx_supervisor_last_error(NULL, err, sizeof err) == 0);
    pmx_supervisor_free(NULL);
    pmx_supervisor_free(v);

    /* plant */
    pmx_plant *p = NULL;
    EXPECT(pmx_plant_new(NULL, &p, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_new(c, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_new(c, &p, err, sizeof err) == PMX_OK);
    EXPECT(pmx_plant_state_len(NULL) == 0 && pmx_plant_state_len(p) == PMX_STATE_LEN);
    EXPECT(pmx_plant_set_state(NULL, s, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_set_state(p, NULL, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_set_state(p, s, 1) != PMX_OK);
    EXPECT(pmx_plant_state(NULL, s, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_state(p, NULL, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_state(p, s, 0) == PMX_BUFFER_TOO_SMALL);
    EXPECT(pmx_plant_step(NULL, 0.0, 0.0, 1e-3) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_plant_step(p, NAN, 0.0, 1e-3) == PMX_INVALID_INPUT);
    EXPECT(pmx_plant_step(p, 0.0, 0.0, -1.0) == PMX_INVALID_INPUT);
    EXPECT(isnan(pmx_plant_time(NULL)));
    EXPECT(!pmx_plant_end_stop_hit(NULL));
    EXPECT(pmx_plant_last_error(NULL, err, sizeof err) == 0);
    pmx_plant_free(NULL);
    pmx_plant_free(p);

    /* simulated rig */
    pmx_rig *r = NULL;
    EXPECT(pmx_rig_new(NULL, &r, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_new(c, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_new(c, &r, err, sizeof err) == PMX_OK);
    EXPECT(pmx_rig_measure(NULL, m) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_measure(r, NULL) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_advance(NULL, u) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_advance(r, NULL) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_state(NULL, s, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_state(r, NULL, PMX_STATE_LEN) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_state(r, s, 1) == PMX_BUFFER_TOO_SMALL);
    pmx_metrics met;
    memset(&met, 0, sizeof met);
    met.size = sizeof met;
    EXPECT(pmx_rig_metrics(NULL, &met) == PMX_NULL_ARGUMENT);
    EXPECT(pmx_rig_metrics(r, NULL) == PMX_NULL_ARGUMENT);
    EXPECT(isnan(pmx_rig_time(NULL)));
    EXPECT(pmx_rig_last_error(NULL, err, sizeof err) == 0);
    pmx_rig_free(NULL);
    pmx_rig_free(r);

    /* the runner and its drivers */
    {
        pmx_supervisor *sv = NULL;
        pmx_controller *ct = NULL;
        EXPECT(pmx_supervisor_new(c, &sv, err, sizeof err) == PMX_OK);
        EXPECT(pmx_controller_new(c, &ct, err, sizeof err) == PMX_OK);
        const double dt = pmx_config_inner_sample_time(c);
        pmx_runner_options o;
        EXPECT(pmx_runner_options_init(NULL, dt) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_options_init(&o, dt) == PMX_OK && o.size == sizeof o);
        o.priority = 0;
        o.wait = PMX_WAIT_SLEEP;
        driver d;
        memset(&d, 0, sizeof d);
        pmx_io io = io_of(&d), bad;
        pmx_runner *rn = NULL;
        EXPECT(pmx_runner_new(NULL, NULL, &io, &o, &rn, err, sizeof err) == PMX_NULL_ARGUMENT && rn == NULL);
        EXPECT(pmx_runner_new(ct, sv, &io, &o, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "not both"));
        EXPECT(pmx_runner_new(NULL, sv, NULL, &o, &rn, err, sizeof err) == PMX_NULL_ARGUMENT && contains(err, "io"));
        EXPECT(pmx_runner_new(NULL, sv, &io, NULL, &rn, err, sizeof err) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_new(NULL, sv, &io, &o, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
        bad = io;
        bad.read = NULL;
        EXPECT(pmx_runner_new(NULL, sv, &bad, &o, &rn, err, sizeof err) == PMX_NULL_ARGUMENT && contains(err, "io.read"));
        bad = io;
        bad.write = NULL;
        EXPECT(pmx_runner_new(NULL, sv, &bad, &o, &rn, err, sizeof err) == PMX_NULL_ARGUMENT && contains(err, "io.write"));
        bad = io;
        bad.version = PMX_IO_VERSION + 1;
        EXPECT(pmx_runner_new(NULL, sv, &bad, &o, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "io.version"));
        bad = io;
        bad.period = NAN;
        EXPECT(pmx_runner_new(NULL, sv, &bad, &o, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "io.period"));
        pmx_runner_options ob = o;
        ob.size = 8;
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "options.size"));
        ob = o;
        ob.wait = 7;
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "options.wait"));
        ob = o;
        ob.period = 2 * dt;
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT);
        ob = o;
        ob.settle_limit = -1.0;
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "settle_limit"));
        ob = o;
        ob.record_path = "/no/such/folder/run.mcap";
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT);
        ob = o;
        ob.record_meta = "no equals sign";
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "record_meta"));
        ob = o;
        ob.live = "not an address";
        EXPECT(pmx_runner_new(NULL, sv, &io, &ob, &rn, err, sizeof err) == PMX_INVALID_INPUT &&
               contains(err, "live: cannot listen on"));
        EXPECT(d.closed == 0);

        /* a driver that fails: closed valves last, its error, closed once at free */
        d.fail_at = 30;
        EXPECT(pmx_runner_new(NULL, sv, &io, &o, &rn, err, sizeof err) == PMX_OK && rn != NULL);
        pmx_runner_stop(rn); /* stop before start: nothing */
        pmx_runner_stop(NULL);
        EXPECT(pmx_runner_wait(rn) == PMX_OK);
        EXPECT(pmx_runner_run(NULL, 1.0) == PMX_NULL_ARGUMENT && pmx_runner_wait(NULL) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_start(rn, -1.0) == PMX_INVALID_INPUT);
        EXPECT(pmx_runner_run(rn, 1.0) == PMX_SOLVER_FAILED);
        EXPECT(pmx_runner_last_error(rn, err, sizeof err) > 0 && contains(err, "driver's read failed"));
        EXPECT(pmx_runner_last_error(NULL, err, sizeof err) == 0);
        EXPECT(d.writes == 30 && d.last[0] == 0.0 && d.last[1] == 0.0);
        pmx_runner_report rep;
        memset(&rep, 0, sizeof rep);
        rep.size = sizeof rep;
        EXPECT(pmx_runner_status(NULL, &rep) == PMX_NULL_ARGUMENT && pmx_runner_status(rn, NULL) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_status(rn, &rep) == PMX_OK && rep.phase == 4 && rep.cycles == 29);
        pmx_runner_timing st;
        memset(&st, 0, sizeof st);
        st.size = sizeof st;
        EXPECT(pmx_runner_stats(NULL, &st) == PMX_NULL_ARGUMENT && pmx_runner_stats(rn, NULL) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_stats(rn, &st) == PMX_OK && st.cycles == 29 && !st.paced);
        size_t need = 0;
        EXPECT(pmx_runner_learned_toml(rn, c, err, sizeof err, &need) == PMX_INVALID_INPUT); /* no learning */
        EXPECT(pmx_runner_learned_toml(rn, NULL, err, sizeof err, &need) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_learned_toml(NULL, c, err, sizeof err, &need) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_learned_toml(rn, c, NULL, 0, &need) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_live_address(rn, err, sizeof err, &need) == PMX_INVALID_INPUT); /* no live view */
        EXPECT(pmx_runner_live_address(NULL, err, sizeof err, &need) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_live_address(rn, NULL, 0, &need) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_runner_live_address(rn, err, sizeof err, NULL) == PMX_NULL_ARGUMENT);
        EXPECT(!pmx_runner_running(rn) && !pmx_runner_running(NULL));
        pmx_learning_report lr;
        memset(&lr, 0, sizeof lr);
        lr.size = sizeof lr;
        EXPECT(pmx_runner_learning(rn, &lr) == PMX_OK && !lr.enabled);
        EXPECT(pmx_runner_learning(NULL, &lr) == PMX_NULL_ARGUMENT && pmx_runner_learning(rn, NULL) == PMX_NULL_ARGUMENT);
        pmx_runner_free(rn);
        EXPECT(d.closed == 1);

        /* NaN readings: the supervisor's dropout path, then its safe state; the run itself succeeds */
        memset(&d, 0, sizeof d);
        d.nan_from = 20;
        EXPECT(pmx_runner_new(NULL, sv, &io, &o, &rn, err, sizeof err) == PMX_OK);
        EXPECT(pmx_runner_run(rn, 1.0) == PMX_OK);
        EXPECT(pmx_runner_status(rn, &rep) == PMX_OK && rep.level == 3);
        /* a restart with a dead sensor fails at the controller's reset (valves closed) */
        EXPECT(pmx_runner_run(rn, 1.0) == PMX_INVALID_INPUT && d.last[0] == 0.0 && d.last[1] == 0.0);
        /* free while running: the safe stop, then the driver closed */
        d.nan_from = 0;
        EXPECT(pmx_runner_start(rn, INFINITY) == PMX_OK && pmx_runner_running(rn));
        EXPECT(pmx_runner_start(rn, 1.0) == PMX_INVALID_INPUT);
        pmx_runner_stop(rn);
        pmx_runner_stop(rn); /* double stop */
        EXPECT(pmx_runner_wait(rn) == PMX_OK);
        EXPECT(pmx_runner_start(rn, INFINITY) == PMX_OK);
        pmx_runner_free(rn);
        EXPECT(d.closed == 1 && d.last[0] == 0.0 && d.last[1] == 0.0);
        pmx_runner_free(NULL);

        /* the built-in simulated rig and the reference */
        pmx_io sim;
        EXPECT(pmx_io_sim_rig(NULL, false, &sim, err, sizeof err) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_io_sim_rig(c, false, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_io_sim_rig(c, false, &sim, err, sizeof err) == PMX_OK && sim.version == PMX_IO_VERSION);
        sim.close(sim.user);
        pmx_io udp;
        EXPECT(pmx_io_udp(NULL, 5005, 1.0, &udp, err, sizeof err) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_io_udp("127.0.0.1", 5005, 1.0, NULL, err, sizeof err) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_io_udp("127.0.0.1", 5005, NAN, &udp, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "timeout"));
        EXPECT(pmx_io_udp("no such host", 5005, 0.1, &udp, err, sizeof err) == PMX_INVALID_INPUT);
        EXPECT(pmx_io_udp("127.0.0.1", 9, 0.2, &udp, err, sizeof err) == PMX_INVALID_INPUT && contains(err, "no rig server"));
        double ref[4];
        EXPECT(pmx_controller_reference(NULL, 0.0, ref) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_controller_reference(ct, NAN, ref) == PMX_INVALID_INPUT);
        EXPECT(pmx_controller_reference(ct, 0.0, NULL) == PMX_NULL_ARGUMENT);
        EXPECT(pmx_supervisor_reference(sv, 0.0, ref) == PMX_OK && ref[0] > 0.0);
        EXPECT(pmx_supervisor_reference(NULL, 0.0, ref) == PMX_NULL_ARGUMENT);
        pmx_controller_free(ct);
        pmx_supervisor_free(sv);
    }

    pmx_config_free(c);
    EXPECT(pmx_version() != NULL && pmx_abi_version() == PMX_ABI_VERSION);
    printf("bad input through the C ABI: %d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}

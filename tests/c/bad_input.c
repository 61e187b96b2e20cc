/* Bad input through the C ABI, from C, built with -Wall -Wextra -Werror and run plain and under
 * AddressSanitizer + UndefinedBehaviorSanitizer by .ci/run: NULL for every pointer argument of every
 * function, NaN and inf in every measurement entry, a time that goes backwards, malformed TOML, an unknown
 * key, an unknown built-in, error buffers of length 0 and 1, short arrays. Each call must return its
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

    pmx_config_free(c);
    EXPECT(pmx_version() != NULL && pmx_abi_version() == PMX_ABI_VERSION);
    printf("bad input through the C ABI: %d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}

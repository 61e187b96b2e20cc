/* A runner driver in C, as a shared library that pm_axis.NativeIO loads (docs/runner.md): copy it and put
 * your DAQ's or fieldbus's calls where this one reads and writes the simulated rig.
 *
 * The library exports pmx_driver_open(config, &io, err, err_len), which opens the hardware and fills a
 * pmx_io. The runner then calls io.read and io.write from its loop thread, once per cycle each, without the
 * GIL, and io.close once at the end. Here `config` names the scenario whose simulated rig stands in for the
 * hardware: a built-in name ("rig") or a scenario's TOML text.
 *
 *   cmake -S examples -B build -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build   # build/libpmx_driver_sim.so
 *   python -c 'import pm_axis as p; s = p.Scenario.builtin("rig"); c = p.Supervisor(s);
 *              p.Runner(c, p.NativeIO("build/libpmx_driver_sim.so", "rig"), c.inner_sample_time).run(10)' */
#include <pm_axis.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The driver's state: here the simulated rig; on a rig, the DAQ's handles. */
typedef struct {
    pmx_config *cfg;
    pmx_rig *rig;
} driver;

/* One reading: x_S (m), v_S (m/s), p_l and p_r (Pa absolute). A reading that did not come: NaN. */
static int32_t drv_read(void *user, double *measurement) {
    driver *d = (driver *)user;
    return pmx_rig_measure(d->rig, measurement); /* your DAQ: encoder, velocity, two pressure sensors */
}

/* The two spool commands in [-1, 1], held until the next write. */
static int32_t drv_write(void *user, const double *command) {
    driver *d = (driver *)user;
    return pmx_rig_advance(d->rig, command); /* your DAQ: the two proportional valves */
}

static void drv_close(void *user) {
    driver *d = (driver *)user;
    pmx_rig_free(d->rig);
    pmx_config_free(d->cfg);
    free(d);
}

__attribute__((visibility("default"))) int32_t pmx_driver_open(const char *config, pmx_io *out, char *err,
                                                              size_t err_len) {
    driver *d = calloc(1, sizeof *d);
    if (!d) return PMX_INTERNAL;
    pmx_status s = pmx_config_builtin(config, &d->cfg, err, err_len);
    if (s != PMX_OK) s = pmx_config_from_toml(config, strlen(config), &d->cfg, err, err_len);
    if (s == PMX_OK) s = pmx_rig_new(d->cfg, &d->rig, err, err_len);
    if (s != PMX_OK) {
        pmx_config_free(d->cfg);
        free(d);
        return s;
    }
    memset(out, 0, sizeof *out);
    out->version = PMX_IO_VERSION;
    out->paced = true; /* hardware keeps to the wall clock */
    out->period = pmx_config_inner_sample_time(d->cfg);
    out->user = d;
    out->read = drv_read;
    out->write = drv_write;
    out->close = drv_close;
    return PMX_OK;
}

/* A small FMI 3.0 importer of the pm-axis FMUs (docs/fmu.md): loads each FMU's shared library with
 * dlopen, finds all 75 functions of fmi3Functions.h, makes bad calls (a NULL instance, a wrong
 * instantiation token, a step before the initialisation, a wrong step size and communication point, a
 * wrong value reference, an unsupported function, an unknown log category) and checks that each answers
 * fmi3Error with a log message, then co-simulates the controller FMU and the rig FMU in Gauss-Seidel
 * order at the inner sample time, saves both FMU states half-way, runs on, restores them and runs again,
 * and checks that the two runs give the same samples bit for bit.
 *
 * Usage: importer CONTROLLER_DIR RIG_DIR [SECONDS]
 *   the directories of the two unpacked FMUs (unzip F.fmu -d DIR). Exit code 0: every check passed.
 * Build: cc -std=c11 -Wall -Wextra -Iexamples/fmu/fmi3 examples/fmu/importer.c -ldl -o importer
 *   (tests/test_fmu.py builds and runs it under AddressSanitizer and UndefinedBehaviorSanitizer).
 *
 * The value references are those of docs/fmu.md's table: the controller's inputs x_S, v_S, p_l, p_r are
 * 1..4, its outputs s_l, s_r are 5, 6; the rig's inputs s_l, s_r are 1, 2, its outputs x_S, v_S, p_l, p_r
 * are 3..6 and x_true is 7. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

#define N_FUNCTIONS 75
static const char *const FUNCTIONS[N_FUNCTIONS] = {
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation", "fmi3InstantiateScheduledExecution", "fmi3FreeInstance",
    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3EnterEventMode", "fmi3Terminate",
    "fmi3Reset", "fmi3GetFloat32", "fmi3GetFloat64", "fmi3GetInt8", "fmi3GetUInt8", "fmi3GetInt16",
    "fmi3GetUInt16", "fmi3GetInt32", "fmi3GetUInt32", "fmi3GetInt64", "fmi3GetUInt64", "fmi3GetBoolean",
    "fmi3GetString", "fmi3GetBinary", "fmi3GetClock", "fmi3SetFloat32", "fmi3SetFloat64", "fmi3SetInt8",
    "fmi3SetUInt8", "fmi3SetInt16", "fmi3SetUInt16", "fmi3SetInt32", "fmi3SetUInt32", "fmi3SetInt64",
    "fmi3SetUInt64", "fmi3SetBoolean", "fmi3SetString", "fmi3SetBinary", "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies", "fmi3GetFMUState",
    "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState", "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode", "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction", "fmi3GetShiftDecimal", "fmi3GetShiftFraction", "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction", "fmi3SetShiftDecimal", "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep", "fmi3SetTime", "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators", "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates", "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates", "fmi3EnterStepMode", "fmi3GetOutputDerivatives", "fmi3DoStep",
    "fmi3ActivateModelPartition",
};

/* The functions this importer calls. */
typedef struct {
    void *lib;
    char token[256];
    char resources[4096];
    double dt;
    fmi3GetVersionTYPE *GetVersion;
    fmi3SetDebugLoggingTYPE *SetDebugLogging;
    fmi3InstantiateCoSimulationTYPE *Instantiate;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3EnterInitializationModeTYPE *EnterInit;
    fmi3ExitInitializationModeTYPE *ExitInit;
    fmi3TerminateTYPE *Terminate;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3GetFMUStateTYPE *GetFMUState;
    fmi3SetFMUStateTYPE *SetFMUState;
    fmi3FreeFMUStateTYPE *FreeFMUState;
    fmi3SerializedFMUStateSizeTYPE *SerializedSize;
    fmi3SerializeFMUStateTYPE *Serialize;
    fmi3DeserializeFMUStateTYPE *Deserialize;
    fmi3GetNumberOfContinuousStatesTYPE *GetNumberOfContinuousStates;
    fmi3DoStepTYPE *DoStep;
} Fmu;

static int failures = 0;
static int messages = 0;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    messages++;
    printf("  log [%s, status %d]: %s\n", category, (int)status, message);
}

static void check(int ok, const char *what) {
    printf("%s: %s\n", ok ? "ok" : "FAILED", what);
    if (!ok) failures++;
}

/* A bad call: it must answer fmi3Error and send one more log message. */
static void check_refused(fmi3Status s, int before, const char *what) {
    char line[512];
    snprintf(line, sizeof line, "%s -> fmi3Error with a log message (status %d, %d message(s))", what, (int)s,
             messages - before);
    check(s == fmi3Error && messages > before, line);
}

/* Reads instantiationToken and DefaultExperiment stepSize from DIR/modelDescription.xml. */
static int read_description(const char *dir, Fmu *f) {
    char path[4200];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *fp = fopen(path, "rb");
    if (!fp) return 0;
    static char xml[1 << 20];
    size_t n = fread(xml, 1, sizeof xml - 1, fp);
    fclose(fp);
    xml[n] = 0;
    const char *t = strstr(xml, "instantiationToken=\"");
    const char *s = strstr(xml, "stepSize=\"");
    if (!t || !s) return 0;
    t += strlen("instantiationToken=\"");
    size_t len = strcspn(t, "\"");
    if (len >= sizeof f->token) return 0;
    memcpy(f->token, t, len);
    f->token[len] = 0;
    f->dt = strtod(s + strlen("stepSize=\""), NULL);
    snprintf(f->resources, sizeof f->resources, "%s/resources/", dir);
    return f->dt > 0;
}

static int load(const char *dir, const char *identifier, Fmu *f) {
    char path[4200];
    memset(f, 0, sizeof *f);
    if (!read_description(dir, f)) {
        fprintf(stderr, "importer: cannot read %s/modelDescription.xml\n", dir);
        return 0;
    }
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, identifier);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "importer: dlopen %s: %s\n", path, dlerror());
        return 0;
    }
    int found = 0;
    for (int i = 0; i < N_FUNCTIONS; i++) found += dlsym(f->lib, FUNCTIONS[i]) != NULL;
    char line[256];
    snprintf(line, sizeof line, "%s exports %d of the %d functions of fmi3Functions.h", identifier, found,
             N_FUNCTIONS);
    check(found == N_FUNCTIONS, line);
#define SYM(field, name) *(void **)(&f->field) = dlsym(f->lib, name)
    SYM(GetVersion, "fmi3GetVersion");
    SYM(SetDebugLogging, "fmi3SetDebugLogging");
    SYM(Instantiate, "fmi3InstantiateCoSimulation");
    SYM(FreeInstance, "fmi3FreeInstance");
    SYM(EnterInit, "fmi3EnterInitializationMode");
    SYM(ExitInit, "fmi3ExitInitializationMode");
    SYM(Terminate, "fmi3Terminate");
    SYM(GetFloat64, "fmi3GetFloat64");
    SYM(SetFloat64, "fmi3SetFloat64");
    SYM(GetFMUState, "fmi3GetFMUState");
    SYM(SetFMUState, "fmi3SetFMUState");
    SYM(FreeFMUState, "fmi3FreeFMUState");
    SYM(SerializedSize, "fmi3SerializedFMUStateSize");
    SYM(Serialize, "fmi3SerializeFMUState");
    SYM(Deserialize, "fmi3DeserializeFMUState");
    SYM(GetNumberOfContinuousStates, "fmi3GetNumberOfContinuousStates");
    SYM(DoStep, "fmi3DoStep");
#undef SYM
    return found == N_FUNCTIONS;
}

static fmi3Instance instantiate(const Fmu *f, const char *name, const char *token) {
    return f->Instantiate(name, token, f->resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                          logger, NULL);
}

static fmi3Status step(const Fmu *f, fmi3Instance inst, double t, double h) {
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = 0.0;
    return f->DoStep(inst, t, h, fmi3True, &event, &terminate, &early, &last);
}

/* The bad calls on the controller FMU. */
static void bad_calls(const Fmu *f) {
    int before;
    fmi3Float64 v = 0.0;
    const fmi3ValueReference out_vr = 5, bad_vr = 999;

    check(strcmp(f->GetVersion(), "3.0") == 0, "fmi3GetVersion is 3.0");
    /* A NULL instance has no logger: the message goes to stderr. */
    check(step(f, NULL, 0.0, f->dt) == fmi3Error, "fmi3DoStep(NULL) -> fmi3Error");
    check(f->GetFloat64(NULL, &out_vr, 1, &v, 1) == fmi3Error, "fmi3GetFloat64(NULL) -> fmi3Error");
    f->FreeInstance(NULL);

    before = messages;
    fmi3Instance wrong = instantiate(f, "wrong token", "pm-axis/0.0.0/controller/0000000000000000");
    check(wrong == NULL && messages > before, "a wrong instantiation token -> NULL with a log message");

    fmi3Instance c = instantiate(f, "bad calls", f->token);
    check(c != NULL, "fmi3InstantiateCoSimulation with the model description's token");
    if (!c) return;
    before = messages;
    check_refused(step(f, c, 0.0, f->dt), before, "fmi3DoStep before the initialisation");
    before = messages;
    check_refused(f->GetFloat64(c, &out_vr, 1, &v, 1), before, "fmi3GetFloat64 of an output before the initialisation");
    check(f->EnterInit(c, fmi3False, 0.0, 0.0, fmi3True, 1.0) == fmi3OK, "fmi3EnterInitializationMode");
    check(f->ExitInit(c) == fmi3OK, "fmi3ExitInitializationMode");
    before = messages;
    check_refused(step(f, c, 0.0, 1.5 * f->dt), before, "fmi3DoStep with 1.5 inner samples");
    before = messages;
    check_refused(step(f, c, 0.0, -f->dt), before, "fmi3DoStep with a negative step");
    before = messages;
    check_refused(step(f, c, 3.0 * f->dt, f->dt), before, "fmi3DoStep from another time than the FMU's");
    before = messages;
    check_refused(f->GetFloat64(c, &bad_vr, 1, &v, 1), before, "fmi3GetFloat64 of value reference 999");
    before = messages;
    check_refused(f->SetFloat64(c, &out_vr, 1, &v, 1), before, "fmi3SetFloat64 of an output");
    before = messages;
    check_refused(f->GetFloat64(c, &out_vr, 1, NULL, 1), before, "fmi3GetFloat64 into NULL");
    before = messages;
    size_t n = 0;
    check_refused(f->GetNumberOfContinuousStates(c, &n), before, "fmi3GetNumberOfContinuousStates (unsupported)");
    before = messages;
    fmi3String unknown = "logEverything";
    check_refused(f->SetDebugLogging(c, fmi3True, 1, &unknown), before, "fmi3SetDebugLogging of an unknown category");
    before = messages;
    check_refused(f->GetFMUState(c, NULL), before, "fmi3GetFMUState into NULL");
    before = messages;
    fmi3FMUState s = NULL;
    const fmi3Byte junk[16] = {1, 2, 3};
    check_refused(f->Deserialize(c, junk, sizeof junk, &s), before, "fmi3DeserializeFMUState of junk");
    /* After the refused calls the instance still steps. */
    check(step(f, c, 0.0, f->dt) == fmi3OK, "fmi3DoStep after the refused calls");
    check(f->Terminate(c) == fmi3OK, "fmi3Terminate");
    f->FreeInstance(c);
}

/* The Gauss-Seidel loop from sample k0 to k1: controller first, then rig; x_true of each sample into x. */
static int run(const Fmu *cf, fmi3Instance c, const Fmu *rf, fmi3Instance r, long k0, long k1, double *x) {
    const fmi3ValueReference meas_vr[5] = {3, 4, 5, 6, 7}, cin_vr[4] = {1, 2, 3, 4}, cmd_vr[2] = {5, 6},
                             rin_vr[2] = {1, 2};
    double y[5], u[2];
    for (long k = k0; k < k1; k++) {
        double t = (double)k * cf->dt;
        if (rf->GetFloat64(r, meas_vr, 5, y, 5) != fmi3OK) return 0;
        x[k - k0] = y[4];
        if (cf->SetFloat64(c, cin_vr, 4, y, 4) != fmi3OK || step(cf, c, t, cf->dt) != fmi3OK) return 0;
        if (cf->GetFloat64(c, cmd_vr, 2, u, 2) != fmi3OK) return 0;
        if (rf->SetFloat64(r, rin_vr, 2, u, 2) != fmi3OK || step(rf, r, t, rf->dt) != fmi3OK) return 0;
    }
    return 1;
}

static void cosimulate(const Fmu *cf, const Fmu *rf, double seconds) {
    fmi3Instance c = instantiate(cf, "controller", cf->token), r = instantiate(rf, "rig", rf->token);
    check(c && r, "both FMUs instantiated");
    if (!c || !r) return;
    check(cf->EnterInit(c, fmi3False, 0.0, 0.0, fmi3True, seconds) == fmi3OK && cf->ExitInit(c) == fmi3OK &&
              rf->EnterInit(r, fmi3False, 0.0, 0.0, fmi3True, seconds) == fmi3OK && rf->ExitInit(r) == fmi3OK,
          "both FMUs initialised");
    long n = (long)floor(seconds / cf->dt + 0.5), half = n / 2;
    double *first = calloc((size_t)n, sizeof(double)), *second = calloc((size_t)n, sizeof(double));
    double *third = calloc((size_t)n, sizeof(double));
    fmi3FMUState cs = NULL, rs = NULL, cs2 = NULL, rs2 = NULL;
    check(first && second && third && run(cf, c, rf, r, 0, half, first), "the first half of the co-simulation");
    check(cf->GetFMUState(c, &cs) == fmi3OK && rf->GetFMUState(r, &rs) == fmi3OK, "both states saved");
    /* Serialized and deserialized too. */
    size_t cn = 0, rn = 0;
    check(cf->SerializedSize(c, cs, &cn) == fmi3OK && rf->SerializedSize(r, rs, &rn) == fmi3OK, "state sizes");
    fmi3Byte *cb = malloc(cn), *rb = malloc(rn);
    check(cb && rb && cf->Serialize(c, cs, cb, cn) == fmi3OK && rf->Serialize(r, rs, rb, rn) == fmi3OK,
          "both states serialized");
    check(run(cf, c, rf, r, half, n, first + half), "the second half");
    check(cf->SetFMUState(c, cs) == fmi3OK && rf->SetFMUState(r, rs) == fmi3OK, "both states restored");
    check(run(cf, c, rf, r, half, n, second + half), "the second half again");
    check(cf->Deserialize(c, cb, cn, &cs2) == fmi3OK && rf->Deserialize(r, rb, rn, &rs2) == fmi3OK &&
              cf->SetFMUState(c, cs2) == fmi3OK && rf->SetFMUState(r, rs2) == fmi3OK,
          "both states deserialized and restored");
    check(run(cf, c, rf, r, half, n, third + half), "the second half a third time");
    check(memcmp(first + half, second + half, (size_t)(n - half) * sizeof(double)) == 0 &&
              memcmp(first + half, third + half, (size_t)(n - half) * sizeof(double)) == 0,
          "the restored runs give the same samples bit for bit");
    printf("x_true at %.3f s: %.9f m\n", (double)(n - 1) * cf->dt, first[n - 1]);
    cf->FreeFMUState(c, &cs);
    rf->FreeFMUState(r, &rs);
    cf->FreeFMUState(c, &cs2);
    rf->FreeFMUState(r, &rs2);
    check(cs == NULL && rs == NULL, "fmi3FreeFMUState sets the state to NULL");
    free(cb);
    free(rb);
    free(first);
    free(second);
    free(third);
    cf->Terminate(c);
    rf->Terminate(r);
    cf->FreeInstance(c);
    rf->FreeInstance(r);
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s CONTROLLER_DIR RIG_DIR [SECONDS]\n", argv[0]);
        return 2;
    }
    double seconds = argc > 3 ? strtod(argv[3], NULL) : 2.0;
    Fmu cf, rf;
    if (!load(argv[1], "pm_axis_controller", &cf) || !load(argv[2], "pm_axis_rig", &rf)) return 1;
    bad_calls(&cf);
    cosimulate(&cf, &rf, seconds);
    dlclose(cf.lib);
    dlclose(rf.lib);
    printf("%d check(s) failed\n", failures);
    return failures ? 1 : 0;
}

/*
 * memcheck_driver.c: drives GearPair.so through its FMI 2.0 C ABI the way a C importer does, for
 * valgrind memcheck (tests/python/test_fmu_memcheck.py compiles and runs it).
 *
 *   memcheck_driver <path/to/GearPair.so> <GUID> [instances] [periods]
 *
 * It dlopen()s the library, instantiates many instances (all alive at once), initialises and
 * steps them, gets/sets/serializes/deserializes FMU states (copying states between instances,
 * leaving some states for fmi2FreeInstance to free), resets and re-runs them, makes deliberate
 * misuse calls (each must return fmi2Error and log a message starting with the function's name),
 * and frees everything. The logger is a real C-variadic function formatting with vsnprintf.
 * A hostile part: a logger that frees its instance while the logCalls trace of fmi2DoStep is
 * sent, handles used after they were freed (also when a new instance or state is made in
 * between), and calls on one instance from a second thread while a first one runs.
 * Exit status 0 when every check held; 1 with a message on stderr otherwise.
 */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- fmi2TypesPlatform.h / fmi2FunctionTypes.h (the subset used here, verbatim types) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component fmi2InstantiateTYPE(fmi2String, fmi2Type, fmi2String, fmi2String,
                                          const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void fmi2FreeInstanceTYPE(fmi2Component);
typedef fmi2Status fmi2SetDebugLoggingTYPE(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
typedef fmi2Status fmi2SetupExperimentTYPE(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                           fmi2Boolean, fmi2Real);
typedef fmi2Status fmi2ComponentOnlyTYPE(fmi2Component);
typedef fmi2Status fmi2GetRealTYPE(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status fmi2SetRealTYPE(fmi2Component, const fmi2ValueReference[], size_t,
                                   const fmi2Real[]);
typedef fmi2Status fmi2GetIntegerTYPE(fmi2Component, const fmi2ValueReference[], size_t,
                                      fmi2Integer[]);
typedef fmi2Status fmi2GetFMUstateTYPE(fmi2Component, fmi2FMUstate *);
typedef fmi2Status fmi2SetFMUstateTYPE(fmi2Component, fmi2FMUstate);
typedef fmi2Status fmi2FreeFMUstateTYPE(fmi2Component, fmi2FMUstate *);
typedef fmi2Status fmi2SerializedFMUstateSizeTYPE(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status fmi2SerializeFMUstateTYPE(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
typedef fmi2Status fmi2DeSerializeFMUstateTYPE(fmi2Component, const fmi2Byte[], size_t,
                                               fmi2FMUstate *);
typedef fmi2Status fmi2DoStepTYPE(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status fmi2GetRealStatusTYPE(fmi2Component, const fmi2StatusKind, fmi2Real *);

static struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetDebugLoggingTYPE *SetDebugLogging;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2ComponentOnlyTYPE *EnterInitializationMode, *ExitInitializationMode, *Terminate, *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2SetRealTYPE *SetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2DoStepTYPE *DoStep;
    fmi2GetRealStatusTYPE *GetRealStatus;
} F;

enum { XI = 1, FEXT = 11, X = 12, V = 13, LYAPUNOV = 17, STEPS = 8 };
static const double TWO_PI = 6.283185307179586;

/* ---- logging: one record per instance, filled by a real variadic logger ---- */
typedef struct {
    int count;
    int errors;
    char last[512];
    char last_category[64];
} LogRecord;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String format, ...) {
    LogRecord *record = (LogRecord *)env;
    va_list args;
    va_start(args, format);
    vsnprintf(record->last, sizeof record->last, format, args);
    va_end(args);
    snprintf(record->last_category, sizeof record->last_category, "%s", category ? category : "");
    record->count++;
    if (status == fmi2Error || status == fmi2Fatal) record->errors++;
    if (getenv("MEMCHECK_DRIVER_VERBOSE"))
        fprintf(stderr, "[%s %d %s] %s\n", name ? name : "?", (int)status, record->last_category,
                record->last);
}

static int failures = 0;

/* A logger that frees its instance when it sees the logCalls trace of fmi2DoStep. */
typedef struct {
    LogRecord record;
    fmi2Component self;
    int freed;
} FreeingEnv;

static void freeing_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                           fmi2String category, fmi2String format, ...) {
    FreeingEnv *e = (FreeingEnv *)env;
    va_list args;
    va_start(args, format);
    vsnprintf(e->record.last, sizeof e->record.last, format, args);
    va_end(args);
    (void)name;
    e->record.count++;
    if (status == fmi2Error || status == fmi2Fatal) e->record.errors++;
    if (!e->freed && category && strcmp(category, "logCalls") == 0 &&
        strcmp(e->record.last, "fmi2DoStep") == 0) {
        e->freed = 1;
        F.FreeInstance(e->self); /* the master frees the instance from inside the call */
    }
}

/* A thread stepping one instance. */
typedef struct {
    fmi2Component c;
    int steps;
    int refused;
} Stepper;

static void *step_many(void *arg) {
    Stepper *s = (Stepper *)arg;
    for (int k = 0; k < s->steps; k++) {
        fmi2Status status = F.DoStep(s->c, k * TWO_PI, TWO_PI, 1);
        if (status == fmi2Error) s->refused++;
        else if (status != fmi2OK) s->refused += 1000; /* never fmi2Fatal */
    }
    return NULL;
}

#define CHECK(cond, ...)                                                   \
    do {                                                                   \
        if (!(cond)) {                                                     \
            fprintf(stderr, "memcheck_driver: line %d: ", __LINE__);      \
            fprintf(stderr, __VA_ARGS__);                                  \
            fputc('\n', stderr);                                           \
            failures++;                                                    \
        }                                                                  \
    } while (0)

#define OK(call) CHECK((call) == fmi2OK, "%s did not return fmi2OK", #call)

/* A misuse call: fmi2Error and a new log line starting with "<function>: ". */
#define REFUSED(record, function, call)                                                      \
    do {                                                                                     \
        int before_ = (record)->count;                                                       \
        fmi2Status status_ = (call);                                                         \
        CHECK(status_ == fmi2Error, "%s returned %d, expected fmi2Error", #call, (int)status_); \
        CHECK((record)->count > before_, "%s logged nothing", #call);                       \
        CHECK(strncmp((record)->last, function ": ", strlen(function) + 2) == 0,            \
              "%s logged \"%s\", not starting with \"%s: \"", #call, (record)->last, function); \
    } while (0)

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "memcheck_driver: %s is not exported: %s\n", name, dlerror());
        exit(1);
    }
    return p;
}

static double get_real(fmi2Component c, fmi2ValueReference vr) {
    double value = NAN;
    CHECK(F.GetReal(c, &vr, 1, &value) == fmi2OK, "fmi2GetReal(%u) failed", vr);
    return value;
}

/* The serialized current state of `c` (malloc'ed; *size set). */
static fmi2Byte *serialize(fmi2Component c, size_t *size) {
    fmi2FMUstate state = NULL;
    OK(F.GetFMUstate(c, &state));
    OK(F.SerializedFMUstateSize(c, state, size));
    fmi2Byte *blob = malloc(*size);
    OK(F.SerializeFMUstate(c, state, blob, *size));
    OK(F.FreeFMUstate(c, &state));
    CHECK(state == NULL, "fmi2FreeFMUstate did not set the handle to NULL");
    return blob;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s GearPair.so GUID [instances] [periods]\n", argv[0]);
        return 2;
    }
    const char *guid = argv[2];
    int n = argc > 3 ? atoi(argv[3]) : 50;
    int periods = argc > 4 ? atoi(argv[4]) : 20;
    if (n < 2 || periods < 2) {
        fprintf(stderr, "memcheck_driver: need at least 2 instances and 2 periods\n");
        return 2;
    }

    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "memcheck_driver: dlopen: %s\n", dlerror());
        return 1;
    }
    *(void **)&F.Instantiate = symbol(lib, "fmi2Instantiate");
    *(void **)&F.FreeInstance = symbol(lib, "fmi2FreeInstance");
    *(void **)&F.SetDebugLogging = symbol(lib, "fmi2SetDebugLogging");
    *(void **)&F.SetupExperiment = symbol(lib, "fmi2SetupExperiment");
    *(void **)&F.EnterInitializationMode = symbol(lib, "fmi2EnterInitializationMode");
    *(void **)&F.ExitInitializationMode = symbol(lib, "fmi2ExitInitializationMode");
    *(void **)&F.Terminate = symbol(lib, "fmi2Terminate");
    *(void **)&F.Reset = symbol(lib, "fmi2Reset");
    *(void **)&F.GetReal = symbol(lib, "fmi2GetReal");
    *(void **)&F.SetReal = symbol(lib, "fmi2SetReal");
    *(void **)&F.GetInteger = symbol(lib, "fmi2GetInteger");
    *(void **)&F.GetFMUstate = symbol(lib, "fmi2GetFMUstate");
    *(void **)&F.SetFMUstate = symbol(lib, "fmi2SetFMUstate");
    *(void **)&F.FreeFMUstate = symbol(lib, "fmi2FreeFMUstate");
    *(void **)&F.SerializedFMUstateSize = symbol(lib, "fmi2SerializedFMUstateSize");
    *(void **)&F.SerializeFMUstate = symbol(lib, "fmi2SerializeFMUstate");
    *(void **)&F.DeSerializeFMUstate = symbol(lib, "fmi2DeSerializeFMUstate");
    *(void **)&F.DoStep = symbol(lib, "fmi2DoStep");
    *(void **)&F.GetRealStatus = symbol(lib, "fmi2GetRealStatus");

    LogRecord *logs = calloc((size_t)n, sizeof *logs);
    fmi2CallbackFunctions *callbacks = malloc((size_t)n * sizeof *callbacks);
    fmi2Component *c = calloc((size_t)n, sizeof *c);
    fmi2FMUstate *kept = calloc((size_t)n, sizeof *kept); /* left for fmi2FreeInstance to free */
    double *x_mid = calloc((size_t)n, sizeof *x_mid);
    double *x_end = calloc((size_t)n, sizeof *x_end);

    /* Instantiation refusals (nothing may leak from them). */
    {
        LogRecord r = {0};
        fmi2CallbackFunctions cb = {logger, calloc, free, NULL, &r};
        CHECK(F.Instantiate("bad", fmi2CoSimulation, "{not-this-guid}", NULL, &cb, 0, 0) == NULL,
              "a foreign GUID was accepted");
        CHECK(strncmp(r.last, "fmi2Instantiate: ", 17) == 0, "GUID refusal logged \"%s\"", r.last);
        CHECK(F.Instantiate("bad", (fmi2Type)2, guid, NULL, &cb, 0, 0) == NULL,
              "fmuType 2 was accepted");
        CHECK(F.Instantiate(NULL, fmi2CoSimulation, guid, NULL, &cb, 0, 0) == NULL,
              "a NULL instanceName was accepted");
        CHECK(F.Instantiate("bad", fmi2CoSimulation, guid, NULL, NULL, 0, 0) == NULL,
              "NULL callbacks were accepted");
        CHECK(r.errors == 3, "%d refusals logged, expected 3", r.errors);
        F.FreeInstance(NULL);
    }

    /* All instances alive at once. */
    for (int i = 0; i < n; i++) {
        char name[32];
        snprintf(name, sizeof name, "gear%d", i);
        fmi2CallbackFunctions cb = {logger, calloc, free, NULL, &logs[i]};
        memcpy(&callbacks[i], &cb, sizeof cb);
        c[i] = F.Instantiate(name, fmi2CoSimulation, guid, "file:///tmp/Gear%20Pair/resources",
                             &callbacks[i], 0, i % 7 == 0 /* some with every call traced */);
        CHECK(c[i] != NULL, "fmi2Instantiate %d failed: %s", i, logs[i].last);
        if (!c[i]) return 1;
        if (i % 5 == 1) {
            const fmi2String categories[] = {"logCalls", "logStatusError"};
            OK(F.SetDebugLogging(c[i], 1, 2, categories));
        }
        OK(F.SetupExperiment(c[i], 0, 0.0, 0.0, 0, 0.0));
        OK(F.EnterInitializationMode(c[i]));
        fmi2ValueReference refs[] = {XI, FEXT};
        fmi2Real values[] = {0.01 + 0.19 * i / (n - 1), 0.0};
        OK(F.SetReal(c[i], refs, 2, values));
        OK(F.ExitInitializationMode(c[i]));
    }

    /* Step round-robin, half the run; keep a state of each; serialize it into a neighbour. */
    const double T = TWO_PI;
    for (int k = 0; k < periods / 2; k++)
        for (int i = 0; i < n; i++) OK(F.DoStep(c[i], k * T, T, 1));
    for (int i = 0; i < n; i++) {
        x_mid[i] = get_real(c[i], X);
        OK(F.GetFMUstate(c[i], &kept[i]));
    }
    for (int i = 0; i < n; i++) {
        for (int k = periods / 2; k < periods; k++) OK(F.DoStep(c[i], k * T, T, 1));
        x_end[i] = get_real(c[i], X);
        double t = NAN;
        OK(F.GetRealStatus(c[i], fmi2LastSuccessfulTime, &t));
        CHECK(t == 0.0 + (double)periods * T, "instance %d: time %.17g after %d periods", i, t,
              periods);
    }

    /* Misuse on every instance: refused, logged, nothing changes. */
    for (int i = 0; i < n; i++) {
        LogRecord *r = &logs[i];
        double t = periods * T, value = 0.0;
        fmi2ValueReference vr = XI, unknown = 4000000000u;
        fmi2FMUstate state = NULL;
        REFUSED(r, "fmi2DoStep", F.DoStep(c[i], t, -1.0, 1));
        REFUSED(r, "fmi2DoStep", F.DoStep(c[i], t + 1.0, 1.0, 1));
        REFUSED(r, "fmi2GetReal", F.GetReal(c[i], NULL, 1, &value));
        REFUSED(r, "fmi2GetReal", F.GetReal(c[i], &unknown, 1, &value));
        value = NAN;
        REFUSED(r, "fmi2SetReal", F.SetReal(c[i], &vr, 1, &value));
        REFUSED(r, "fmi2EnterInitializationMode", F.EnterInitializationMode(c[i]));
        REFUSED(r, "fmi2SetFMUstate", F.SetFMUstate(c[i], (fmi2FMUstate)0x1000));
        REFUSED(r, "fmi2SetFMUstate", F.SetFMUstate(c[i], kept[(i + 1) % n]));
        size_t size = 0;
        fmi2Byte *blob = serialize(c[i], &size);
        REFUSED(r, "fmi2DeSerializeFMUstate", F.DeSerializeFMUstate(c[i], blob, size - 9, &state));
        blob[size / 2] ^= 0x10;
        REFUSED(r, "fmi2DeSerializeFMUstate", F.DeSerializeFMUstate(c[i], blob, size, &state));
        REFUSED(r, "fmi2DeSerializeFMUstate", F.DeSerializeFMUstate(c[i], NULL, size, &state));
        REFUSED(r, "fmi2SerializeFMUstate", F.SerializeFMUstate(c[i], kept[i], blob, 8));
        free(blob);
        CHECK(state == NULL, "a refused deserialization returned a state");
        CHECK(get_real(c[i], X) == x_end[i], "instance %d: x changed by refused calls", i);
    }

    /* Restore the mid-run state through a serialized copy made by the neighbour instance, and
     * check that the second half is reproduced bit for bit. */
    for (int i = 0; i < n; i++) {
        int j = (i + 1) % n;
        fmi2FMUstate copy = NULL, back = NULL;
        size_t size = 0;
        OK(F.SerializedFMUstateSize(c[i], kept[i], &size));
        fmi2Byte *blob = malloc(size);
        OK(F.SerializeFMUstate(c[i], kept[i], blob, size));
        OK(F.DeSerializeFMUstate(c[j], blob, size, &copy)); /* j holds i's state for a moment */
        OK(F.DeSerializeFMUstate(c[j], blob, size, &copy)); /* overwriting the same handle */
        free(blob);
        OK(F.SerializedFMUstateSize(c[j], copy, &size));    /* and hands it back serialized */
        blob = malloc(size);
        OK(F.SerializeFMUstate(c[j], copy, blob, size));
        OK(F.FreeFMUstate(c[j], &copy));
        OK(F.DeSerializeFMUstate(c[i], blob, size, &back));
        free(blob);
        OK(F.SetFMUstate(c[i], back));
        CHECK(get_real(c[i], X) == x_mid[i], "instance %d: x restored via %d differs", i, j);
        OK(F.FreeFMUstate(c[i], &back));
        OK(F.SetFMUstate(c[i], kept[i]));
        CHECK(get_real(c[i], X) == x_mid[i], "instance %d: restored x differs", i);
        for (int k = periods / 2; k < periods; k++) OK(F.DoStep(c[i], k * T, T, 1));
        CHECK(get_real(c[i], X) == x_end[i], "instance %d: the restored run differs", i);
        if (i % 2 == 0) OK(F.FreeFMUstate(c[i], &kept[i])); /* odd ones: freed by FreeInstance */
    }

    /* Reset, re-run a few periods, terminate; reset once more from Terminated. */
    for (int i = 0; i < n; i++) {
        OK(F.Reset(c[i]));
        OK(F.SetupExperiment(c[i], 0, 0.0, 0.0, 1, 100.0));
        OK(F.EnterInitializationMode(c[i]));
        OK(F.ExitInitializationMode(c[i]));
        OK(F.DoStep(c[i], 0.0, 2.5, 1));
        OK(F.Terminate(c[i]));
        REFUSED(&logs[i], "fmi2Terminate", F.Terminate(c[i]));
        if (i % 3 == 0) OK(F.Reset(c[i]));
    }

    for (int i = 0; i < n; i++) F.FreeInstance(c[i]);
    F.FreeInstance(NULL);

    /* ---- hostile importers ---- */
    {
        /* The logger frees the instance during the logCalls trace of fmi2DoStep: the step
         * completes on the still-live instance (the free is deferred until it returns). */
        FreeingEnv env = {{0}, NULL, 0};
        fmi2CallbackFunctions cb = {freeing_logger, calloc, free, NULL, &env};
        fmi2Component h = F.Instantiate("freeing", fmi2CoSimulation, guid, NULL, &cb, 0, 1);
        CHECK(h != NULL, "instantiate for the freeing logger");
        env.self = h;
        OK(F.EnterInitializationMode(h));
        OK(F.ExitInitializationMode(h));
        OK(F.DoStep(h, 0.0, 3.0 * TWO_PI, 1));
        CHECK(env.freed == 1, "the logger did not free the instance");
        CHECK(F.DoStep(h, 3.0 * TWO_PI, 1.0, 1) == fmi2Error, "a freed instance stepped");
        F.FreeInstance(h); /* a second free of a freed handle: harmless */

        /* A freed instance's handle, after a new instance was made: refused, and a second free
         * of it leaves the new one alone. */
        LogRecord r = {0};
        fmi2CallbackFunctions plain = {logger, calloc, free, NULL, &r};
        fmi2Component old = F.Instantiate("old", fmi2CoSimulation, guid, NULL, &plain, 0, 0);
        F.FreeInstance(old);
        fmi2Component fresh = F.Instantiate("fresh", fmi2CoSimulation, guid, NULL, &plain, 0, 0);
        CHECK(fresh != old, "a freed instance handle came back");
        F.FreeInstance(old);
        OK(F.EnterInitializationMode(fresh));
        OK(F.ExitInitializationMode(fresh));
        CHECK(F.DoStep(old, 0.0, 1.0, 1) == fmi2Error, "a freed handle stepped");

        /* A freed FMU state's handle, after a new state was made: refused. */
        fmi2FMUstate first = NULL, second = NULL;
        OK(F.GetFMUstate(fresh, &first));
        fmi2FMUstate stale = first;
        OK(F.FreeFMUstate(fresh, &first));
        OK(F.GetFMUstate(fresh, &second));
        CHECK(second != stale, "a freed state handle came back");
        REFUSED(&r, "fmi2SetFMUstate", F.SetFMUstate(fresh, stale));
        REFUSED(&r, "fmi2FreeFMUstate", F.FreeFMUstate(fresh, &stale));
        OK(F.SetFMUstate(fresh, second));

        /* Two threads step the same instance at once: each call runs alone or is refused; a
         * free from the main thread while they run is deferred. */
        Stepper a = {fresh, 200, 0}, b = {fresh, 200, 0};
        pthread_t ta, tb;
        CHECK(pthread_create(&ta, NULL, step_many, &a) == 0, "pthread_create");
        CHECK(pthread_create(&tb, NULL, step_many, &b) == 0, "pthread_create");
        pthread_join(ta, NULL);
        pthread_join(tb, NULL);
        CHECK(a.refused < 1000 && b.refused < 1000, "a concurrent call returned fmi2Fatal");
        F.FreeInstance(fresh);
    }

    int total = 0;
    for (int i = 0; i < n; i++) total += logs[i].count;
#ifdef MEMCHECK_SELFTEST_LEAK
    /* Only for the test's self-check: a block lost on purpose, which valgrind must report. */
    static char *volatile lost;
    lost = malloc(100);
    snprintf(lost, 100, "lost on purpose");
    lost = NULL;
#endif
    printf("memcheck_driver: %d instances, %d periods, %d log messages, %d failed checks\n", n,
           periods, total, failures);

    free(logs);
    free(callbacks);
    free(c);
    free(kept);
    free(x_mid);
    free(x_end);
    CHECK(dlclose(lib) == 0, "dlclose: %s", dlerror());
    return failures == 0 ? 0 : 1;
}

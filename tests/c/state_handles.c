/*
 * state_handles.c: makes N FMU states of one GearPair instance, looks each up once
 * (fmi2SetFMUstate) and frees them, for a count of instructions under valgrind's callgrind
 * (tests/python/test_fmu_hostile.py). With a lookup that scans a list the work grows as N^2;
 * with a map, as N.
 *
 *   state_handles <path/to/GearPair.so> <GUID> <N>
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef int fmi2Status;
typedef struct {
    void *logger, *allocateMemory, *freeMemory, *stepFinished, *componentEnvironment;
} fmi2CallbackFunctions;
typedef fmi2Component (*Instantiate)(const char *, int, const char *, const char *,
                                      const fmi2CallbackFunctions *, int, int);
typedef fmi2Status (*StateCall)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetState)(fmi2Component, fmi2FMUstate);
typedef void (*FreeInstance)(fmi2Component);

int main(int argc, char **argv) {
    if (argc != 4) return 2;
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) return 3;
    Instantiate instantiate = (Instantiate)dlsym(lib, "fmi2Instantiate");
    StateCall get = (StateCall)dlsym(lib, "fmi2GetFMUstate");
    StateCall free_state = (StateCall)dlsym(lib, "fmi2FreeFMUstate");
    SetState set = (SetState)dlsym(lib, "fmi2SetFMUstate");
    FreeInstance free_instance = (FreeInstance)dlsym(lib, "fmi2FreeInstance");
    int n = atoi(argv[3]);
    fmi2CallbackFunctions callbacks = {0};
    fmi2Component c = instantiate("states", 1, argv[2], NULL, &callbacks, 0, 0);
    if (!c) return 4;
    fmi2FMUstate *states = calloc((size_t)n, sizeof *states);
    int failed = 0;
    for (int i = 0; i < n; i++) failed += get(c, &states[i]) != 0;
    for (int i = 0; i < n; i++) failed += set(c, states[i]) != 0;
    for (int i = n - 1; i >= 0; i--) failed += free_state(c, &states[i]) != 0;
    free(states);
    free_instance(c);
    printf("%d states, %d failed calls\n", n, failed);
    return failed ? 1 : 0;
}

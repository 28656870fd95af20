/* A plain C FMI 2.0 / 3.0 co-simulation host for the tests (no Python, no FMI headers).
 *
 * usage: host FMI DIR MODEL TOKEN T0 DT NSTEPS CYCLES OUTVRS [VR=VALUE ...]
 *   FMI     2 or 3
 *   DIR     the unzipped FMU; MODEL its model identifier; TOKEN the guid / instantiationToken
 *   OUTVRS  comma-separated value references of Float64 (Real) variables to print, or "-"
 *   VR=VALUE  Float64 (Real) inputs or parameters set before initialisation
 * Each of CYCLES cycles loads the binary with dlopen, instantiates, sets up, initialises,
 * steps NSTEPS times, terminates, frees and dlcloses. It prints one CSV row per
 * communication point (time then the outputs, %.17g: exact round trip), "cycle,N" before each
 * cycle. Exit status: 0 done, 2 the binary cannot be loaded, 3 instantiation failed, 4 a call
 * returned an error status, 1 bad usage. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*fn)(void);

static void logger2(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    (void)env;
    fprintf(stderr, "[%s status %d %s] %s\n", name ? name : "", status, cat ? cat : "", msg);
}

static void logger3(void *env, int status, const char *cat, const char *msg) {
    (void)env;
    fprintf(stderr, "[status %d %s] %s\n", status, cat ? cat : "", msg);
}

typedef struct {
    void *logger, *alloc, *freem, *stepFinished, *env;
} callbacks2;

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) { fprintf(stderr, "missing %s\n", name); exit(2); }
    return p;
}

#define CALL(expr, what) do { int s_ = (expr); if (s_ > 1) { fprintf(stderr, "%s: status %d\n", what, s_); return 4; } } while (0)

static int run(int fmi, const char *dir, const char *model, const char *token, double t0, double dt, long nsteps,
               unsigned *outs, size_t nout, unsigned *setvr, double *setval, size_t nset) {
    char path[8192], uri[8192];
    snprintf(path, sizeof path, fmi == 2 ? "%s/binaries/linux64/%s.so" : "%s/binaries/x86_64-linux/%s.so", dir,
             model);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    double *values = calloc(nout ? nout : 1, sizeof(double));
    void *c;
    if (fmi == 2) {
        void *(*inst)(const char *, int, const char *, const char *, const callbacks2 *, int, int) =
            (void *(*)(const char *, int, const char *, const char *, const callbacks2 *, int, int))sym(lib, "fmi2Instantiate");
        int (*setup)(void *, int, double, double, int, double) = (int (*)(void *, int, double, double, int, double))sym(lib, "fmi2SetupExperiment");
        int (*enter)(void *) = (int (*)(void *))sym(lib, "fmi2EnterInitializationMode");
        int (*exit_)(void *) = (int (*)(void *))sym(lib, "fmi2ExitInitializationMode");
        int (*setr)(void *, const unsigned *, size_t, const double *) = (int (*)(void *, const unsigned *, size_t, const double *))sym(lib, "fmi2SetReal");
        int (*getr)(void *, const unsigned *, size_t, double *) = (int (*)(void *, const unsigned *, size_t, double *))sym(lib, "fmi2GetReal");
        int (*step)(void *, double, double, int) = (int (*)(void *, double, double, int))sym(lib, "fmi2DoStep");
        int (*term)(void *) = (int (*)(void *))sym(lib, "fmi2Terminate");
        void (*freei)(void *) = (void (*)(void *))sym(lib, "fmi2FreeInstance");
        static callbacks2 cb = {(void *)logger2, NULL, NULL, NULL, NULL};
        cb.alloc = (void *)calloc; cb.freem = (void *)free;
        c = inst("host", 1, token, uri, &cb, 0, 0);
        if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 3; }
        CALL(setup(c, 0, 0.0, t0, 0, 0.0), "fmi2SetupExperiment");
        for (size_t i = 0; i < nset; i++) CALL(setr(c, &setvr[i], 1, &setval[i]), "fmi2SetReal");
        CALL(enter(c), "fmi2EnterInitializationMode");
        CALL(exit_(c), "fmi2ExitInitializationMode");
        for (long n = 0; n <= nsteps; n++) {
            double t = t0 + n * dt;
            if (n > 0) CALL(step(c, t0 + (n - 1) * dt, dt, 1), "fmi2DoStep");
            if (nout) CALL(getr(c, outs, nout, values), "fmi2GetReal");
            printf("%.17g", t);
            for (size_t i = 0; i < nout; i++) printf(",%.17g", values[i]);
            printf("\n");
            fflush(stdout);
        }
        CALL(term(c), "fmi2Terminate");
        freei(c);
    } else {
        void *(*inst)(const char *, const char *, const char *, int, int, int, int, const unsigned *, size_t, void *,
                      void *, void *) =
            (void *(*)(const char *, const char *, const char *, int, int, int, int, const unsigned *, size_t, void *, void *, void *))
                sym(lib, "fmi3InstantiateCoSimulation");
        int (*enter)(void *, int, double, double, int, double) = (int (*)(void *, int, double, double, int, double))sym(lib, "fmi3EnterInitializationMode");
        int (*exit_)(void *) = (int (*)(void *))sym(lib, "fmi3ExitInitializationMode");
        int (*setr)(void *, const unsigned *, size_t, const double *, size_t) = (int (*)(void *, const unsigned *, size_t, const double *, size_t))sym(lib, "fmi3SetFloat64");
        int (*getr)(void *, const unsigned *, size_t, double *, size_t) = (int (*)(void *, const unsigned *, size_t, double *, size_t))sym(lib, "fmi3GetFloat64");
        int (*step)(void *, double, double, int, int *, int *, int *, double *) = (int (*)(void *, double, double, int, int *, int *, int *, double *))sym(lib, "fmi3DoStep");
        int (*term)(void *) = (int (*)(void *))sym(lib, "fmi3Terminate");
        void (*freei)(void *) = (void (*)(void *))sym(lib, "fmi3FreeInstance");
        c = inst("host", token, uri + 7, 1, 0, 0, 0, NULL, 0, NULL, (void *)logger3, NULL);
        if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); return 3; }
        for (size_t i = 0; i < nset; i++) CALL(setr(c, &setvr[i], 1, &setval[i], 1), "fmi3SetFloat64");
        CALL(enter(c, 0, 0.0, t0, 0, 0.0), "fmi3EnterInitializationMode");
        CALL(exit_(c), "fmi3ExitInitializationMode");
        for (long n = 0; n <= nsteps; n++) {
            double t = t0 + n * dt;
            int event = 0, terminate = 0, early = 0;
            double last = 0;
            if (n > 0) CALL(step(c, t0 + (n - 1) * dt, dt, 1, &event, &terminate, &early, &last), "fmi3DoStep");
            if (nout) CALL(getr(c, outs, nout, values, nout), "fmi3GetFloat64");
            printf("%.17g", t);
            for (size_t i = 0; i < nout; i++) printf(",%.17g", values[i]);
            printf("\n");
            fflush(stdout);
        }
        CALL(term(c), "fmi3Terminate");
        freei(c);
    }
    free(values);
    if (dlclose(lib) != 0) { fprintf(stderr, "dlclose: %s\n", dlerror()); return 2; }
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 10) { fprintf(stderr, "usage: host FMI DIR MODEL TOKEN T0 DT NSTEPS CYCLES OUTVRS [VR=VALUE ...]\n"); return 1; }
    int fmi = atoi(argv[1]);
    double t0 = atof(argv[5]), dt = atof(argv[6]);
    long nsteps = atol(argv[7]);
    int cycles = atoi(argv[8]);
    unsigned outs[4096];
    size_t nout = 0;
    if (strcmp(argv[9], "-") != 0)
        for (char *s = strtok(argv[9], ","); s && nout < 4096; s = strtok(NULL, ",")) outs[nout++] = (unsigned)atol(s);
    size_t nset = (size_t)(argc - 10);
    unsigned *setvr = calloc(nset + 1, sizeof(unsigned));
    double *setval = calloc(nset + 1, sizeof(double));
    for (size_t i = 0; i < nset; i++) {
        char *eq = strchr(argv[10 + i], '=');
        if (!eq) return 1;
        setvr[i] = (unsigned)atol(argv[10 + i]);
        setval[i] = strtod(eq + 1, NULL);
    }
    for (int k = 0; k < cycles; k++) {
        printf("cycle,%d\n", k);
        int rc = run(fmi, argv[2], argv[3], argv[4], t0, dt, nsteps, outs, nout, setvr, setval, nset);
        if (rc) return rc;
    }
    free(setvr); free(setval);
    return 0;
}

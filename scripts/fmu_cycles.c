/* Instantiate / step / (state) / free cycles of the FMU's library, for a leak checker.
 *
 *   cc -O1 -g -o target/fmu_cycles scripts/fmu_cycles.c -ldl
 *   valgrind --leak-check=full target/fmu_cycles target/fmu/unpacked/binaries/linux64/FdemSpecimen.so \
 *       target/fmu/unpacked/resources 300 [OUTDIR]
 *
 * Every cycle: fmi2Instantiate, parameters (element_size 5 mm, 1 thread), setup, init,
 * 3 steps, get/serialise/deserialise/set/free an FMU state, 2 more steps, terminate, free;
 * every 50th cycle also writes result.nc into OUTDIR (when given); odd cycles also go
 * through fmi2Reset and a second initialisation, and every 10th cycle uses the FMI 3 API
 * instead. scripts/leakcheck.sh runs it (see there).
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Comp;
typedef unsigned int Vr;
typedef int (*f_c)(Comp);
typedef void (*f_free)(Comp);
typedef void (*logger2)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger2 logger;
    void *alloc;
    void *freem;
    void *stepFinished;
    void *env;
} Callbacks2;
typedef Comp (*f_inst2)(const char *, int, const char *, const char *, const Callbacks2 *, int, int);
typedef int (*f_setup)(Comp, int, double, double, int, double);
typedef int (*f_setreal)(Comp, const Vr *, size_t, const double *);
typedef int (*f_setint)(Comp, const Vr *, size_t, const int *);
typedef int (*f_setstr)(Comp, const Vr *, size_t, const char *const *);
typedef int (*f_getreal)(Comp, const Vr *, size_t, double *);
typedef int (*f_dostep)(Comp, double, double, int);
typedef int (*f_getstate)(Comp, void **);
typedef int (*f_setstate)(Comp, void *);
typedef int (*f_size)(Comp, void *, size_t *);
typedef int (*f_ser)(Comp, void *, char *, size_t);
typedef int (*f_deser)(Comp, const char *, size_t, void **);

typedef void (*logger3)(void *, int, const char *, const char *);
typedef Comp (*f_inst3)(const char *, const char *, const char *, int, int, int, int, const Vr *, size_t, void *,
                        logger3, void *);
typedef int (*f_init3)(Comp, int, double, double, int, double);
typedef int (*f_setf64)(Comp, const Vr *, size_t, const double *, size_t);
typedef int (*f_seti32)(Comp, const Vr *, size_t, const int *, size_t);
typedef int (*f_setstr3)(Comp, const Vr *, size_t, const char *const *, size_t);
typedef int (*f_dostep3)(Comp, double, double, int, int *, int *, int *, double *);

static void logger_fmi2(void *env, const char *name, int status, const char *cat, const char *fmt, ...) {
    (void)env, (void)name, (void)cat, (void)fmt;
    if (status > 1) fprintf(stderr, "fmi2 status %d\n", status);
}
static void logger_fmi3(void *env, int status, const char *cat, const char *msg) {
    (void)env, (void)cat;
    if (status > 1) fprintf(stderr, "fmi3 status %d: %s\n", status, msg);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing %s\n", name);
        exit(2);
    }
    return f;
}

#define CHECK(x)                                                   \
    do {                                                           \
        int s_ = (x);                                              \
        if (s_ != 0) {                                             \
            fprintf(stderr, "%s:%d: %s -> %d\n", __FILE__, __LINE__, #x, s_); \
            exit(1);                                               \
        }                                                          \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s LIBRARY RESOURCES CYCLES [OUTDIR]\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    char uri[4096];
    snprintf(uri, sizeof uri, "file://%s", argv[2]);
    char path3[4096];
    snprintf(path3, sizeof path3, "%s/", argv[2]);
    int cycles = atoi(argv[3]);
    const char *outdir = argc > 4 ? argv[4] : NULL;
    const char *guid = "{6f1d7e0c-2b9a-4c55-9e3d-fd3e5a11c0a1}";
    Callbacks2 cb = {logger_fmi2, NULL, NULL, NULL, NULL};
    Vr vr_h = 11, vr_threads = 14, vr_out = 12, vr_v = 1, vr_stress = 21;
    double h = 5e-3, v = 0.2;
    int one = 1;
    for (int c = 0; c < cycles; c++) {
        double stress = 0;
        if (c % 10 == 9) {
            Comp i = ((f_inst3)sym(lib, "fmi3InstantiateCoSimulation"))("c3", guid, path3, 0, 0, 0, 0, NULL, 0,
                                                                          NULL, logger_fmi3, NULL);
            if (!i) return 1;
            CHECK(((f_setf64)sym(lib, "fmi3SetFloat64"))(i, &vr_h, 1, &h, 1));
            CHECK(((f_seti32)sym(lib, "fmi3SetInt32"))(i, &vr_threads, 1, &one, 1));
            CHECK(((f_init3)sym(lib, "fmi3EnterInitializationMode"))(i, 0, 0, 0, 0, 0));
            CHECK(((f_c)sym(lib, "fmi3ExitInitializationMode"))(i));
            int a, b, e;
            double last;
            for (int k = 0; k < 3; k++)
                CHECK(((f_dostep3)sym(lib, "fmi3DoStep"))(i, k * 1e-6, 1e-6, 1, &a, &b, &e, &last));
            void *st = NULL;
            CHECK(((f_getstate)sym(lib, "fmi3GetFMUState"))(i, &st));
            CHECK(((f_setstate)sym(lib, "fmi3SetFMUState"))(i, st));
            CHECK(((f_getstate)sym(lib, "fmi3FreeFMUState"))(i, &st));
            CHECK(((f_c)sym(lib, "fmi3Terminate"))(i));
            ((f_free)sym(lib, "fmi3FreeInstance"))(i);
            continue;
        }
        Comp i = ((f_inst2)sym(lib, "fmi2Instantiate"))("c2", 1, guid, uri, &cb, 0, 0);
        if (!i) return 1;
        int rounds = (c % 2) ? 2 : 1;
        for (int r = 0; r < rounds; r++) {
            CHECK(((f_setreal)sym(lib, "fmi2SetReal"))(i, &vr_h, 1, &h));
            CHECK(((f_setint)sym(lib, "fmi2SetInteger"))(i, &vr_threads, 1, &one));
            char dir[4096];
            if (outdir && c % 50 == 0) {
                snprintf(dir, sizeof dir, "%s/cycle%d", outdir, c);
                const char *d = dir;
                CHECK(((f_setstr)sym(lib, "fmi2SetString"))(i, &vr_out, 1, &d));
            }
            CHECK(((f_setup)sym(lib, "fmi2SetupExperiment"))(i, 0, 0, 0, 0, 0));
            CHECK(((f_c)sym(lib, "fmi2EnterInitializationMode"))(i));
            CHECK(((f_c)sym(lib, "fmi2ExitInitializationMode"))(i));
            CHECK(((f_setreal)sym(lib, "fmi2SetReal"))(i, &vr_v, 1, &v));
            for (int k = 0; k < 3; k++) CHECK(((f_dostep)sym(lib, "fmi2DoStep"))(i, k * 1e-6, 1e-6, 1));
            void *st = NULL, *st2 = NULL;
            size_t n = 0;
            CHECK(((f_getstate)sym(lib, "fmi2GetFMUstate"))(i, &st));
            CHECK(((f_getstate)sym(lib, "fmi2GetFMUstate"))(i, &st)); /* into the existing one */
            CHECK(((f_size)sym(lib, "fmi2SerializedFMUstateSize"))(i, st, &n));
            char *buf = malloc(n);
            CHECK(((f_ser)sym(lib, "fmi2SerializeFMUstate"))(i, st, buf, n));
            CHECK(((f_deser)sym(lib, "fmi2DeSerializeFMUstate"))(i, buf, n, &st2));
            free(buf);
            for (int k = 3; k < 5; k++) CHECK(((f_dostep)sym(lib, "fmi2DoStep"))(i, k * 1e-6, 1e-6, 1));
            CHECK(((f_setstate)sym(lib, "fmi2SetFMUstate"))(i, st2));
            CHECK(((f_getstate)sym(lib, "fmi2FreeFMUstate"))(i, &st));
            CHECK(((f_getstate)sym(lib, "fmi2FreeFMUstate"))(i, &st2));
            for (int k = 3; k < 5; k++) CHECK(((f_dostep)sym(lib, "fmi2DoStep"))(i, k * 1e-6, 1e-6, 1));
            CHECK(((f_getreal)sym(lib, "fmi2GetReal"))(i, &vr_stress, 1, &stress));
            /* a wrong call: refused, nothing leaks */
            if (((f_c)sym(lib, "fmi2EnterInitializationMode"))(i) != 3) return 1;
            CHECK(((f_c)sym(lib, "fmi2Terminate"))(i));
            if (r + 1 < rounds) CHECK(((f_c)sym(lib, "fmi2Reset"))(i));
        }
        ((f_free)sym(lib, "fmi2FreeInstance"))(i);
        if (c % 100 == 0) fprintf(stderr, "cycle %d: axial stress %.6e Pa\n", c, stress);
    }
    dlclose(lib);
    fprintf(stderr, "%d cycles done\n", cycles);
    return 0;
}

/* A minimal FMI 3.0 co-simulation host for the tests (tests/fmus/test_c_host.py):
 * fmi2_host.c with the FMI 3 calls (Float64 for Real, resources as a path).
 *
 * No Python anywhere: it is what a C or C++ simulator does with an FMU.
 *
 *   fmi3_host [--dlclose] STEPS DT SPEC [SPEC ...]
 *   SPEC = UNZIPDIR;MODEL_IDENTIFIER;GUID;IN_VR=VALUE,...;OUT_VR,...
 *
 * An input "bVR=1" is a Boolean, any other a Real; outputs are Reals.
 *
 * Every SPEC is loaded (dlopen of UNZIPDIR/binaries/x86_64-linux/<id>.so, local
 * binding, like most hosts), instantiated, set up at t = 0, the Real inputs
 * are set in Initialization Mode and before every step, and all instances
 * are stepped together STEPS times by DT. After every step each output is
 * printed as "OUT <spec index> <step> <vr> <value>" (%.17g). FMU log
 * messages are printed as "LOG <instance> <status> <category> <message>".
 * At the end every instance is terminated and freed and main returns:
 * 0 if every call returned fmi3OK/fmi3Warning, 3 if an FMU failed (an
 * instance that failed is still freed; one that could not be instantiated
 * is skipped), 2 on bad arguments. With --dlclose every library is unloaded
 * (dlclose) after the instances are freed, as some hosts do.
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define MAX_FMUS 8
#define MAX_VARS 32

typedef struct {
    char name[32];
    void *lib;
    fmi3Instance c;
    int failed;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enterInit;
    fmi3ExitInitializationModeTYPE *exitInit;
    fmi3SetFloat64TYPE *setReal;
    fmi3SetBooleanTYPE *setBoolean;
    fmi3GetFloat64TYPE *getReal;
    fmi3DoStepTYPE *doStep;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *freeInstance;
    int n_in, n_bin, n_out;
    fmi3ValueReference in_vr[MAX_VARS], bin_vr[MAX_VARS], out_vr[MAX_VARS];
    fmi3Float64 in_val[MAX_VARS];
    fmi3Boolean bin_val[MAX_VARS];
} Fmu;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    printf("LOG %s %d %s %s\n", env ? (const char *)env : "", (int)status, category ? category : "",
           message ? message : "");
    fflush(stdout);
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "fmi3_host: missing %s: %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

static int check(Fmu *f, const char *what, fmi3Status s)
{
    if (s > fmi3Warning) {
        printf("FAILED %s %s %d\n", f->name, what, (int)s);
        fflush(stdout);
        f->failed = 1;
        return 0;
    }
    return 1;
}

static int parse_spec(char *spec, Fmu *f, int index, char *dir, size_t dirlen,
                      char **id, char **guid)
{
    char *fields[5];
    for (int i = 0; i < 5; i++) {
        fields[i] = strsep(&spec, ";");
        if (!fields[i]) return 0;
    }
    snprintf(dir, dirlen, "%s", fields[0]);
    *id = fields[1];
    *guid = fields[2];
    snprintf(f->name, sizeof f->name, "fmu%d", index);
    for (char *tok, *s = fields[3]; (tok = strsep(&s, ",")) && *tok;) {
        char *eq = strchr(tok, '=');
        if (!eq || f->n_in == MAX_VARS || f->n_bin == MAX_VARS) return 0;
        *eq = 0;
        if (tok[0] == 'b') {
            f->bin_vr[f->n_bin] = (fmi3ValueReference)strtoul(tok + 1, NULL, 10);
            f->bin_val[f->n_bin++] = atoi(eq + 1) ? fmi3True : fmi3False;
        } else {
            f->in_vr[f->n_in] = (fmi3ValueReference)strtoul(tok, NULL, 10);
            f->in_val[f->n_in++] = strtod(eq + 1, NULL);
        }
    }
    for (char *tok, *s = fields[4]; (tok = strsep(&s, ",")) && *tok;) {
        if (f->n_out == MAX_VARS) return 0;
        f->out_vr[f->n_out++] = (fmi3ValueReference)strtoul(tok, NULL, 10);
    }
    return 1;
}

int main(int argc, char **argv)
{
    int unload = argc > 1 && strcmp(argv[1], "--dlclose") == 0;
    if (unload) {
        argv++;
        argc--;
    }
    if (argc < 4) {
        fprintf(stderr, "usage: fmi3_host STEPS DT SPEC...\n");
        return 2;
    }
    int steps = atoi(argv[1]);
    double dt = strtod(argv[2], NULL);
    int n = argc - 3;
    if (n > MAX_FMUS) return 2;
    static Fmu fmus[MAX_FMUS];
    int rc = 0;

    for (int i = 0; i < n; i++) {
        Fmu *f = &fmus[i];
        char dir[4096], path[4200], uri[4200], *id, *guid;
        if (!parse_spec(argv[3 + i], f, i, dir, sizeof dir, &id, &guid)) {
            fprintf(stderr, "fmi3_host: bad SPEC %d\n", i);
            return 2;
        }
        snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", dir, id);
        snprintf(uri, sizeof uri, "%s/resources/", dir);
        f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (!f->lib) {
            printf("DLOPEN-FAILED %s %s\n", f->name, dlerror());
            return 3;
        }
        f->instantiate = (fmi3InstantiateCoSimulationTYPE *)sym(f->lib, "fmi3InstantiateCoSimulation");
        f->enterInit = (fmi3EnterInitializationModeTYPE *)sym(f->lib, "fmi3EnterInitializationMode");
        f->exitInit = (fmi3ExitInitializationModeTYPE *)sym(f->lib, "fmi3ExitInitializationMode");
        f->setReal = (fmi3SetFloat64TYPE *)sym(f->lib, "fmi3SetFloat64");
        f->setBoolean = (fmi3SetBooleanTYPE *)sym(f->lib, "fmi3SetBoolean");
        f->getReal = (fmi3GetFloat64TYPE *)sym(f->lib, "fmi3GetFloat64");
        f->doStep = (fmi3DoStepTYPE *)sym(f->lib, "fmi3DoStep");
        f->terminate = (fmi3TerminateTYPE *)sym(f->lib, "fmi3Terminate");
        f->freeInstance = (fmi3FreeInstanceTYPE *)sym(f->lib, "fmi3FreeInstance");

        f->c = f->instantiate(f->name, guid, uri, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                              f->name, logger, NULL);
        if (!f->c) {
            printf("INSTANTIATE-FAILED %s\n", f->name);
            f->failed = 1;
            rc = 3;
            continue;
        }
        if (check(f, "enterInitializationMode", f->enterInit(f->c, fmi3False, 0.0, 0.0, fmi3False, 0.0)) &&
            check(f, "setFloat64", f->setReal(f->c, f->in_vr, f->n_in, f->in_val, f->n_in)) &&
            check(f, "setBoolean", f->setBoolean(f->c, f->bin_vr, f->n_bin, f->bin_val, f->n_bin)))
            check(f, "exitInitializationMode", f->exitInit(f->c));
    }

    for (int k = 0; k < steps; k++) {
        for (int i = 0; i < n; i++) {
            Fmu *f = &fmus[i];
            fmi3Float64 out[MAX_VARS], last;
            fmi3Boolean event, stop, early;
            if (f->failed) continue;
            if (!check(f, "setFloat64", f->setReal(f->c, f->in_vr, f->n_in, f->in_val, f->n_in)) ||
                !check(f, "setBoolean", f->setBoolean(f->c, f->bin_vr, f->n_bin, f->bin_val, f->n_bin)) ||
                !check(f, "doStep", f->doStep(f->c, k * dt, dt, fmi3True, &event, &stop, &early, &last)) ||
                !check(f, "getFloat64", f->getReal(f->c, f->out_vr, f->n_out, out, f->n_out)))
                continue;
            for (int j = 0; j < f->n_out; j++)
                printf("OUT %d %d %u %.17g\n", i, k + 1, (unsigned)f->out_vr[j], out[j]);
        }
    }

    for (int i = 0; i < n; i++) {
        Fmu *f = &fmus[i];
        if (!f->c) continue;
        if (!f->failed) check(f, "terminate", f->terminate(f->c));
        f->freeInstance(f->c);
        if (f->failed) rc = 3;
    }
    if (unload)
        for (int i = 0; i < n; i++)
            if (fmus[i].lib) dlclose(fmus[i].lib);
    printf("DONE %d\n", rc);
    fflush(stdout);
    return rc;
}

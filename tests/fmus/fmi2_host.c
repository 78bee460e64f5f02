/* A minimal FMI 2.0 co-simulation host for the tests (tests/fmus/test_c_host.py).
 *
 * No Python anywhere: it is what a C or C++ simulator does with an FMU.
 *
 *   fmi2_host [--dlclose] STEPS DT SPEC [SPEC ...]
 *   SPEC = UNZIPDIR;MODEL_IDENTIFIER;GUID;IN_VR=VALUE,...;OUT_VR,...
 *
 * An input "bVR=1" is a Boolean, any other a Real; outputs are Reals.
 *
 * Every SPEC is loaded (dlopen of UNZIPDIR/binaries/linux64/<id>.so, local
 * binding, like most hosts), instantiated, set up at t = 0, the Real inputs
 * are set in Initialization Mode and before every step, and all instances
 * are stepped together STEPS times by DT. After every step each output is
 * printed as "OUT <spec index> <step> <vr> <value>" (%.17g). FMU log
 * messages are printed as "LOG <instance> <status> <category> <message>".
 * At the end every instance is terminated and freed and main returns:
 * 0 if every call returned fmi2OK/fmi2Warning, 3 if an FMU failed (an
 * instance that failed is still freed; one that could not be instantiated
 * is skipped), 2 on bad arguments. With --dlclose every library is unloaded
 * (dlclose) after the instances are freed, as some hosts do.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 8
#define MAX_VARS 32

typedef struct {
    char name[32];
    void *lib;
    fmi2Component c;
    int failed;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInit;
    fmi2ExitInitializationModeTYPE *exitInit;
    fmi2SetRealTYPE *setReal;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2GetRealTYPE *getReal;
    fmi2DoStepTYPE *doStep;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *freeInstance;
    int n_in, n_bin, n_out;
    fmi2ValueReference in_vr[MAX_VARS], bin_vr[MAX_VARS], out_vr[MAX_VARS];
    fmi2Real in_val[MAX_VARS];
    fmi2Boolean bin_val[MAX_VARS];
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    char text[4096] = "";
    va_list ap;
    (void)env;
    va_start(ap, message);
    if (message) vsnprintf(text, sizeof text, message, ap);   /* message is a format, as in FMI */
    va_end(ap);
    printf("LOG %s %d %s %s\n", instance ? instance : "", (int)status, category ? category : "", text);
    fflush(stdout);
}

static void *sym(void *lib, const char *name)
{
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "fmi2_host: missing %s: %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

static int check(Fmu *f, const char *what, fmi2Status s)
{
    if (s > fmi2Warning) {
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
            f->bin_vr[f->n_bin] = (fmi2ValueReference)strtoul(tok + 1, NULL, 10);
            f->bin_val[f->n_bin++] = atoi(eq + 1) ? fmi2True : fmi2False;
        } else {
            f->in_vr[f->n_in] = (fmi2ValueReference)strtoul(tok, NULL, 10);
            f->in_val[f->n_in++] = strtod(eq + 1, NULL);
        }
    }
    for (char *tok, *s = fields[4]; (tok = strsep(&s, ",")) && *tok;) {
        if (f->n_out == MAX_VARS) return 0;
        f->out_vr[f->n_out++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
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
        fprintf(stderr, "usage: fmi2_host STEPS DT SPEC...\n");
        return 2;
    }
    int steps = atoi(argv[1]);
    double dt = strtod(argv[2], NULL);
    int n = argc - 3;
    if (n > MAX_FMUS) return 2;
    static Fmu fmus[MAX_FMUS];
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    int rc = 0;

    for (int i = 0; i < n; i++) {
        Fmu *f = &fmus[i];
        char dir[4096], path[4200], uri[4200], *id, *guid;
        if (!parse_spec(argv[3 + i], f, i, dir, sizeof dir, &id, &guid)) {
            fprintf(stderr, "fmi2_host: bad SPEC %d\n", i);
            return 2;
        }
        snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
        snprintf(uri, sizeof uri, "file://%s/resources", dir);
        f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (!f->lib) {
            printf("DLOPEN-FAILED %s %s\n", f->name, dlerror());
            return 3;
        }
        f->instantiate = (fmi2InstantiateTYPE *)sym(f->lib, "fmi2Instantiate");
        f->setupExperiment = (fmi2SetupExperimentTYPE *)sym(f->lib, "fmi2SetupExperiment");
        f->enterInit = (fmi2EnterInitializationModeTYPE *)sym(f->lib, "fmi2EnterInitializationMode");
        f->exitInit = (fmi2ExitInitializationModeTYPE *)sym(f->lib, "fmi2ExitInitializationMode");
        f->setReal = (fmi2SetRealTYPE *)sym(f->lib, "fmi2SetReal");
        f->setBoolean = (fmi2SetBooleanTYPE *)sym(f->lib, "fmi2SetBoolean");
        f->getReal = (fmi2GetRealTYPE *)sym(f->lib, "fmi2GetReal");
        f->doStep = (fmi2DoStepTYPE *)sym(f->lib, "fmi2DoStep");
        f->terminate = (fmi2TerminateTYPE *)sym(f->lib, "fmi2Terminate");
        f->freeInstance = (fmi2FreeInstanceTYPE *)sym(f->lib, "fmi2FreeInstance");

        f->c = f->instantiate(f->name, fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2True);
        if (!f->c) {
            printf("INSTANTIATE-FAILED %s\n", f->name);
            f->failed = 1;
            rc = 3;
            continue;
        }
        if (check(f, "setupExperiment", f->setupExperiment(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) &&
            check(f, "enterInitializationMode", f->enterInit(f->c)) &&
            check(f, "setReal", f->setReal(f->c, f->in_vr, f->n_in, f->in_val)) &&
            check(f, "setBoolean", f->setBoolean(f->c, f->bin_vr, f->n_bin, f->bin_val)))
            check(f, "exitInitializationMode", f->exitInit(f->c));
    }

    for (int k = 0; k < steps; k++) {
        for (int i = 0; i < n; i++) {
            Fmu *f = &fmus[i];
            fmi2Real out[MAX_VARS];
            if (f->failed) continue;
            if (!check(f, "setReal", f->setReal(f->c, f->in_vr, f->n_in, f->in_val)) ||
                !check(f, "setBoolean", f->setBoolean(f->c, f->bin_vr, f->n_bin, f->bin_val)) ||
                !check(f, "doStep", f->doStep(f->c, k * dt, dt, fmi2True)) ||
                !check(f, "getReal", f->getReal(f->c, f->out_vr, f->n_out, out)))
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

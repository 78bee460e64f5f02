/* tfcosim FMU launcher: binaries/linux64/<id>.so of a tfcosim FMU (FMI 2.0 co-simulation).
 *
 * Compiled by `tfcosim build` (tfcosim/build/launcher.py) with the system C
 * compiler against the FMI 2 headers shipped with fmpy. It sits in front of
 * pythonfmu's runtime library, which the FMU ships as <id>.pythonfmu.so, and
 * makes the FMU loadable by any FMI host:
 *
 * 1. pythonfmu's library calls the Python C API but does not link libpython
 *    (by design: the process is expected to provide it). In a process without
 *    Python (a C or C++ simulator) it cannot be loaded at all. On the first
 *    call that needs the runtime, if no initialised Python is visible in the
 *    process (Py_IsInitialized, looked up with dlsym(RTLD_DEFAULT)), the
 *    launcher loads libpython with RTLD_NOW | RTLD_GLOBAL (extension modules
 *    such as numpy's resolve the C API from the global scope), initialises it
 *    with the program name set to the configured interpreter (so a virtual
 *    environment's site-packages are on sys.path, exactly as when that
 *    interpreter runs), without Python's signal handlers, and releases the
 *    GIL. In a process that already runs Python (fmpy, libcosimpy, ecospy)
 *    none of this happens.
 *
 * 2. pythonfmu's library keeps its interpreter state in a global
 *    std::shared_ptr and resets it from an ELF destructor. The library has
 *    STB_GNU_UNIQUE symbols, so it is never unloaded before exit(); there
 *    glibc runs the C++ static destructors (which destroy the shared_ptr)
 *    before the ELF destructors, and the late reset writes into freed memory.
 *    The launcher registers an exit handler after loading that library; exit
 *    handlers run in reverse order of registration, so ours calls the
 *    library's finalizePythonInterpreter() while the shared_ptr is still
 *    alive, and the later destructors find nothing left to do. The handler
 *    is registered in every process (Python hosts have the same bug).
 *
 * 3. fmi2GetReal and fmi2SetReal of our FMUs are answered by the launcher
 *    from a buffer of doubles that the Python slave shares with it, without
 *    entering Python, in the states where that is exactly what Python would
 *    answer (fmu_launcher_fmi2.c explains the binding and the rules).
 *
 * Every other fmi2* function is forwarded unchanged (fmu_launcher_fmi2.c).
 * Compiled with -DTFCOSIM_FMI3 the same source is the launcher of the FMI 3
 * builds (pythonfmu3's runtime, same two problems) and forwards the fmi3*
 * functions unchanged, fmi3GetFloat64/SetFloat64 included
 * (fmu_launcher_fmi3.c). Python is never
 * finalised by the launcher (the process is ending, and finalising an
 * interpreter that C extension modules use is not safe from an exit handler).
 *
 * Where the interpreter is: the file <id>.python.cfg next to this library
 * ("executable=..." and "libpython=..." lines, written by the build), or the
 * environment variable TFCOSIM_FMU_PYTHON naming a Python executable (a
 * virtual environment's bin/python works); libpython is then looked up next
 * to that interpreter's installation.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#define ENV_PYTHON "TFCOSIM_FMU_PYTHON"
#define ERR_LEN 2048


#ifdef TFCOSIM_FMI3
#include "fmi3Functions.h"
#define RUNTIME_NAME "FMI 3 runtime"

/* ---------------------------------------------------------------- the real library */

/* every function pythonfmu3 0.3 exports (generated from fmpy's fmi3FunctionTypes.h) */
#define REAL_FUNCTIONS(X) \
    X(fmi3InstantiateModelExchange) X(fmi3InstantiateCoSimulation) X(fmi3InstantiateScheduledExecution) \
    X(fmi3FreeInstance) \
    X(fmi3SetDebugLogging) X(fmi3EnterInitializationMode) X(fmi3ExitInitializationMode) \
    X(fmi3EnterEventMode) X(fmi3Terminate) X(fmi3Reset) X(fmi3GetFloat32) X(fmi3GetFloat64) \
    X(fmi3GetInt8) X(fmi3GetUInt8) X(fmi3GetInt16) X(fmi3GetUInt16) X(fmi3GetInt32) \
    X(fmi3GetUInt32) X(fmi3GetInt64) X(fmi3GetUInt64) X(fmi3GetBoolean) X(fmi3GetString) \
    X(fmi3GetBinary) X(fmi3GetClock) X(fmi3SetFloat32) X(fmi3SetFloat64) X(fmi3SetInt8) \
    X(fmi3SetUInt8) X(fmi3SetInt16) X(fmi3SetUInt16) X(fmi3SetInt32) X(fmi3SetUInt32) \
    X(fmi3SetInt64) X(fmi3SetUInt64) X(fmi3SetBoolean) X(fmi3SetString) X(fmi3SetBinary) \
    X(fmi3SetClock) X(fmi3GetNumberOfVariableDependencies) X(fmi3GetVariableDependencies) \
    X(fmi3GetFMUState) X(fmi3SetFMUState) X(fmi3FreeFMUState) X(fmi3SerializedFMUStateSize) \
    X(fmi3SerializeFMUState) X(fmi3DeserializeFMUState) X(fmi3GetDirectionalDerivative) \
    X(fmi3GetAdjointDerivative) X(fmi3EnterConfigurationMode) X(fmi3ExitConfigurationMode) \
    X(fmi3GetIntervalDecimal) X(fmi3GetIntervalFraction) X(fmi3GetShiftDecimal) \
    X(fmi3GetShiftFraction) X(fmi3SetIntervalDecimal) X(fmi3SetIntervalFraction) \
    X(fmi3SetShiftDecimal) X(fmi3SetShiftFraction) X(fmi3EvaluateDiscreteStates) \
    X(fmi3UpdateDiscreteStates) X(fmi3EnterContinuousTimeMode) X(fmi3CompletedIntegratorStep) \
    X(fmi3SetTime) X(fmi3SetContinuousStates) X(fmi3GetContinuousStateDerivatives) \
    X(fmi3GetEventIndicators) X(fmi3GetContinuousStates) X(fmi3GetNominalsOfContinuousStates) \
    X(fmi3GetNumberOfEventIndicators) X(fmi3GetNumberOfContinuousStates) X(fmi3EnterStepMode) \
    X(fmi3GetOutputDerivatives) X(fmi3DoStep) X(fmi3ActivateModelPartition)
#else
#include "fmi2Functions.h"
#define RUNTIME_NAME "FMU runtime"

/* ---------------------------------------------------------------- the real library */

#define REAL_FUNCTIONS(X)                                                                   \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment)    \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate)          \
    X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString)        \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate)  \
    X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize)                    \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative)     \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep)            \
    X(fmi2CancelStep) X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus)         \
    X(fmi2GetBooleanStatus) X(fmi2GetStringStatus)
#endif

static struct {
#define X(name) name##TYPE *name;
    REAL_FUNCTIONS(X)
#undef X
    void (*finalize)(void);
} real;

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static int loaded;
static char load_error[ERR_LEN];

/* ---------------------------------------------------------------- helpers */

static void fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(load_error, sizeof load_error, fmt, ap);
    va_end(ap);
}

static char *trim(char *s)
{
    while (isspace((unsigned char)*s)) s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1])) *--e = 0;
    return s;
}

/* value of "key=value" (or "key = value") in file path; 1 if found */
static int read_key(const char *path, const char *key, char *out, size_t outlen)
{
    FILE *f = fopen(path, "r");
    char line[PATH_MAX + 64];
    int found = 0;
    if (!f) return 0;
    while (!found && fgets(line, sizeof line, f)) {
        char *eq = strchr(line, '=');
        if (!eq || line[0] == '#') continue;
        *eq = 0;
        if (strcmp(trim(line), key) == 0) {
            snprintf(out, outlen, "%s", trim(eq + 1));
            found = 1;
        }
    }
    fclose(f);
    return found;
}

static void dirname_of(const char *path, char *out, size_t outlen)
{
    snprintf(out, outlen, "%s", path);
    char *slash = strrchr(out, '/');
    if (slash == out) out[1] = 0;
    else if (slash) *slash = 0;
    else snprintf(out, outlen, ".");
}

/* libpython of the interpreter `exe` (used when TFCOSIM_FMU_PYTHON is set):
 * <prefix>/lib[/<multiarch>]/libpythonX.Y.so[.1.0], prefix and X.Y from the
 * venv's pyvenv.cfg (home, version) or from the resolved executable. */
static int libpython_of(const char *exe, char *out, size_t outlen)
{
    char bin[PATH_MAX], cfg[PATH_MAX + 32], home[PATH_MAX], version[64] = "", prefix[PATH_MAX - 64];
    char resolved[PATH_MAX];
    int major = 0, minor = 0;
    dirname_of(exe, bin, sizeof bin);
    snprintf(cfg, sizeof cfg, "%s/../pyvenv.cfg", bin);
    if (read_key(cfg, "home", home, sizeof home)) {
        if (!read_key(cfg, "version", version, sizeof version))
            read_key(cfg, "version_info", version, sizeof version);
        dirname_of(home, prefix, sizeof prefix);
    } else {
        const char *base;
        if (!realpath(exe, resolved)) return 0;
        base = strrchr(resolved, '/') ? strrchr(resolved, '/') + 1 : resolved;
        if (strncmp(base, "python", 6) == 0) snprintf(version, sizeof version, "%s", base + 6);
        dirname_of(resolved, bin, sizeof bin);
        dirname_of(bin, prefix, sizeof prefix);
    }
    if (sscanf(version, "%d.%d", &major, &minor) != 2) return 0;
    const char *dirs[] = {"lib", "lib/x86_64-linux-gnu", "lib/aarch64-linux-gnu", "lib64"};
    const char *suffixes[] = {".so.1.0", ".so"};
    for (size_t d = 0; d < sizeof dirs / sizeof *dirs; d++)
        for (size_t s = 0; s < 2; s++) {
            snprintf(out, outlen, "%s/%s/libpython%d.%d%s", prefix, dirs[d], major, minor, suffixes[s]);
            if (access(out, R_OK) == 0) return 1;
        }
    snprintf(out, outlen, "libpython%d.%d.so.1.0", major, minor);   /* the loader's search path */
    return 1;
}

/* ---------------------------------------------------------------- Python */

typedef int is_initialized_t(void);
typedef wchar_t *decode_locale_t(const char *, size_t *);
typedef void set_program_name_t(const wchar_t *);
typedef void initialize_ex_t(int);
typedef void *save_thread_t(void);
/* PEP 741 (Python 3.14+), used when present: the legacy calls may go away */
typedef void *init_config_create_t(void);
typedef int init_config_set_str_t(void *, const char *, const char *);
typedef int init_config_set_int_t(void *, const char *, long long);
typedef int initialize_from_init_config_t(void *);
typedef int init_config_get_error_t(void *, const char **);
typedef void init_config_free_t(void *);

static int start_python(const char *dir, const char *id)
{
    char cfg[2 * PATH_MAX + 32], exe[PATH_MAX] = "", lib[2 * PATH_MAX + 64] = "";
    const char *override = getenv(ENV_PYTHON);
    void *h;
    snprintf(cfg, sizeof cfg, "%s/%s.python.cfg", dir, id);

    if (override && *override) {
        snprintf(exe, sizeof exe, "%s", override);
        if (!libpython_of(exe, lib, sizeof lib)) {
            fail("%s=%s: cannot tell which libpython belongs to this interpreter", ENV_PYTHON, exe);
            return 0;
        }
    } else if (!read_key(cfg, "executable", exe, sizeof exe) ||
               !read_key(cfg, "libpython", lib, sizeof lib)) {
        fail("no Python interpreter configured: %s is missing or incomplete; "
             "set %s to a Python executable with this FMU's packages", cfg, ENV_PYTHON);
        return 0;
    }
    h = dlopen(lib, RTLD_NOW | RTLD_GLOBAL);
    if (!h) {
        fail("cannot load the Python library %s (%s); set %s to a Python executable "
             "with this FMU's packages", lib, dlerror(), ENV_PYTHON);
        return 0;
    }
    is_initialized_t *is_init = (is_initialized_t *)dlsym(h, "Py_IsInitialized");
    if (!is_init) {
        fail("%s is not a Python library (no Py_IsInitialized)", lib);
        return 0;
    }
    if (is_init()) return 1;   /* this process embeds the same libpython already */

    save_thread_t *save_thread = (save_thread_t *)dlsym(h, "PyEval_SaveThread");
    init_config_create_t *cfg_create = (init_config_create_t *)dlsym(h, "PyInitConfig_Create");
    if (cfg_create) {
        init_config_set_str_t *set_str = (init_config_set_str_t *)dlsym(h, "PyInitConfig_SetStr");
        init_config_set_int_t *set_int = (init_config_set_int_t *)dlsym(h, "PyInitConfig_SetInt");
        initialize_from_init_config_t *init =
            (initialize_from_init_config_t *)dlsym(h, "Py_InitializeFromInitConfig");
        init_config_get_error_t *get_error = (init_config_get_error_t *)dlsym(h, "PyInitConfig_GetError");
        init_config_free_t *cfg_free = (init_config_free_t *)dlsym(h, "PyInitConfig_Free");
        void *c = cfg_create();
        const char *msg = "unknown error";
        if (!c || set_str(c, "program_name", exe) < 0 || set_int(c, "install_signal_handlers", 0) < 0 ||
            init(c) < 0) {
            if (c) get_error(c, &msg);
            fail("cannot initialise Python %s: %s", exe, msg);
            if (c) cfg_free(c);
            return 0;
        }
        cfg_free(c);
    } else {
        decode_locale_t *decode = (decode_locale_t *)dlsym(h, "Py_DecodeLocale");
        set_program_name_t *set_name = (set_program_name_t *)dlsym(h, "Py_SetProgramName");
        initialize_ex_t *init = (initialize_ex_t *)dlsym(h, "Py_InitializeEx");
        if (!decode || !set_name || !init || !save_thread) {
            fail("%s lacks the initialisation functions this launcher uses", lib);
            return 0;
        }
        wchar_t *name = decode(exe, NULL);   /* kept: Python keeps the pointer */
        if (!name) {
            fail("cannot decode the interpreter path %s", exe);
            return 0;
        }
        set_name(name);
        init(0);                              /* 0: no signal handlers */
    }
    if (!is_init()) {
        fail("Python %s did not initialise", exe);
        return 0;
    }
    save_thread();                            /* release the GIL; pythonfmu takes it per call */
    return 1;
}

/* ---------------------------------------------------------------- loading */

static void at_exit(void)
{
    if (real.finalize) real.finalize();
    real.finalize = NULL;
}

static void load(void)
{
    Dl_info info;
    char self[PATH_MAX], dir[PATH_MAX], id[PATH_MAX], lib[2 * PATH_MAX + 32];
    if (!dladdr((void *)&load, &info) || !info.dli_fname) {
        fail("cannot find the launcher's own file");
        return;
    }
    if (!realpath(info.dli_fname, self)) snprintf(self, sizeof self, "%s", info.dli_fname);
    dirname_of(self, dir, sizeof dir);
    const char *base = strrchr(self, '/') ? strrchr(self, '/') + 1 : self;
    snprintf(id, sizeof id, "%s", base);
    char *dot = strrchr(id, '.');
    if (dot) *dot = 0;

    is_initialized_t *is_init = (is_initialized_t *)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (!(is_init && is_init()) && !start_python(dir, id)) return;

    snprintf(lib, sizeof lib, "%s/%s.pythonfmu.so", dir, id);
    void *h = dlopen(lib, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fail("cannot load the " RUNTIME_NAME " %s: %s", lib, dlerror());
        return;
    }
#define X(name)                                                       \
    real.name = (name##TYPE *)dlsym(h, #name);                        \
    if (!real.name) {                                                 \
        fail("the " RUNTIME_NAME " %s does not export %s", lib, #name);    \
        return;                                                       \
    }
    REAL_FUNCTIONS(X)
#undef X
    real.finalize = (void (*)(void))dlsym(h, "finalizePythonInterpreter");
    /* registered after the runtime's static destructors: runs before them */
    if (real.finalize) atexit(at_exit);
    loaded = 1;
}

static int ensure_loaded(void)
{
    pthread_once(&load_once, load);
    return loaded;
}

#ifdef TFCOSIM_FMI3
#include "fmu_launcher_fmi3.c"
#else
#include "fmu_launcher_fmi2.c"
#endif

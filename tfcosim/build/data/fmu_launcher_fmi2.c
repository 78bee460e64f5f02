/* FMI 2 functions of the tfcosim FMU launcher (included by fmu_launcher.c).
 *
 * The component handed to the host is a small struct of the launcher's own
 * (`struct instance`) that holds pythonfmu's component; every function
 * forwards to pythonfmu's with that inner component, except that
 * fmi2GetReal and fmi2SetReal may be answered here, without entering Python,
 * from the values the Python slave shares with the launcher:
 *
 * - While fmi2Instantiate or fmi2Reset is forwarded (pythonfmu then creates
 *   the Python slave), the instance is "pending" in a thread-local slot. The
 *   slave (fmus/_share.py) opens this library file by its path with
 *   RTLD_NOLOAD and calls tfcosim_share() with a `struct tfcosim_shared`: the
 *   address of one double per value reference, one flag byte per value
 *   reference (SHARE_GET: "C may read it", SHARE_SET: "C may write it") and an
 *   `active` word. The launcher binds it to the pending instance.
 * - The slave sets `active` to 1 only in Step Mode (after
 *   fmi2ExitInitializationMode succeeded), when the buffer holds every
 *   flagged value exactly as Python would return it and a set of a flagged
 *   input does nothing in Python but store the value (the slave reads the
 *   inputs from the buffer at fmi2DoStep). It clears `active` before it
 *   leaves Step Mode (fmi2Terminate, fmi2EnterInitializationMode, restoring an
 *   FMU state of another phase).
 * - A get or set is answered here only when the binding exists, `active` is
 *   set and every value reference of the call is below `n` and flagged;
 *   anything else (another state, a value reference out of range or not
 *   flagged) goes to Python unchanged, with the same status and messages.
 * - The binding is dropped before fmi2FreeInstance and fmi2Reset are
 *   forwarded (pythonfmu then releases the slave and its buffer) and after
 *   any call that returned fmi2Error or fmi2Fatal (pythonfmu may have released
 *   the slave then; the instance is answered by Python from then on).
 *
 * - fmi2DoStep in Step Mode: the slave may also share a step function (layout
 *   version 2: `step`, a Python callable taking (t, h)). The launcher then
 *   calls it directly through the Python C API instead of pythonfmu's doStep
 *   path (which looks the method up by name, builds its arguments from a
 *   format string and scans the log queue on every call). The callable
 *   returns STEP_DONE (stepped, nothing logged), STEP_DONE_LOGGED (stepped,
 *   messages queued: handed to the host's logger by a forwarded empty
 *   fmi2GetReal, which drains pythonfmu's queue) or STEP_DECLINED (nothing
 *   changed: a bad step size, a non-finite input, a component error). A
 *   declined step is forwarded to pythonfmu's doStep, so the refusal, its
 *   message and its status are exactly pythonfmu's. A Python exception out of
 *   the callable (e.g. KeyboardInterrupt) is logged with fmi2Fatal and drops
 *   the binding. fmi2GetRealStatus(fmi2LastSuccessfulTime) is answered here
 *   after a step taken this way (pythonfmu did not see it).
 * - fmi2Reset: the slave may share a reset function (`reset`, no arguments)
 *   that puts the same slave back into the state right after instantiation
 *   (start values, no component, Instantiated), which is what pythonfmu's
 *   fmi2Reset gives by creating the slave anew -- without importing,
 *   registering every variable and offering the values again (most of a
 *   Monte Carlo run's set-up). The binding stays. It returns 1; 0 means
 *   "not here" and the call goes to pythonfmu as before.
 *
 * A slave that does not share (pythonfmu's library alone, no launcher; the
 * environment variable TFCOSIM_FMU_NO_SHARE=1; an FMU not built by tfcosim)
 * leaves the binding empty: every call then goes to Python as before.
 */
#include <stdint.h>

#define SHARE_VERSION 2u
#define SHARE_GET 1u
#define SHARE_SET 2u
#define STEP_DECLINED 0
#define STEP_DONE 1
#define STEP_DONE_LOGGED 2

/* the layout the slave fills in (fmus/_share.py, class SharedHeader) */
struct tfcosim_shared {
    uint32_t version;        /* SHARE_VERSION (1: no `step`) */
    uint32_t n;              /* value references 0 .. n-1 have a slot */
    int32_t active;          /* 1: C may answer (written by the slave) */
    int32_t reserved;
    double *values;          /* n values, indexed by value reference */
    const uint8_t *flags;    /* n flags: SHARE_GET | SHARE_SET */
    void *step;              /* version 2: PyObject *, step(t, h) -> STEP_*, or NULL */
    void *reset;             /* version 2: PyObject *, reset() -> 1 (reset in place) or 0, or NULL */
};

struct instance {
    fmi2Component inner;                  /* pythonfmu's component */
    const struct tfcosim_shared *shared;  /* NULL: everything goes to Python */
    int can_step;                         /* 1: call `shared->step` for fmi2DoStep when set */
    int fast_valid;                       /* the last successful step was taken here ... */
    double fast_last;                     /* ... and ended at this time */
    fmi2CallbackFunctions cb;             /* the host's callbacks (fatal messages of the step path) */
    char name[128];                       /* the instance name, for them */
};

/* the few Python C API functions the step path calls (all in the stable ABI), looked up in the
 * process when a slave shares a step function (Python is running then) */
static struct {
    int ok;
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    void *(*Float_FromDouble)(double);
    void *(*Object_CallFunctionObjArgs)(void *, ...);
    long (*Long_AsLong)(void *);
    void (*DecRef)(void *);
    void *(*Err_Occurred)(void);
    void (*Err_Fetch)(void **, void **, void **);
    void *(*Object_Str)(void *);
    void *(*Object_GetAttrString)(void *, const char *);
    const char *(*Unicode_AsUTF8)(void *);
    void (*Err_Clear)(void);
} py;

static int call_slave(struct instance *w, void *fn, const char *label, int with_time, double t, double h);

static int python_api(void)
{
    if (py.ok) return 1;
#define PYFN(field, name) if (!(*(void **)&py.field = dlsym(RTLD_DEFAULT, name))) return 0;
    PYFN(GILState_Ensure, "PyGILState_Ensure") PYFN(GILState_Release, "PyGILState_Release")
    PYFN(Float_FromDouble, "PyFloat_FromDouble") PYFN(Object_CallFunctionObjArgs, "PyObject_CallFunctionObjArgs")
    PYFN(Long_AsLong, "PyLong_AsLong") PYFN(DecRef, "Py_DecRef") PYFN(Err_Occurred, "PyErr_Occurred")
    PYFN(Err_Fetch, "PyErr_Fetch") PYFN(Object_Str, "PyObject_Str")
    PYFN(Object_GetAttrString, "PyObject_GetAttrString") PYFN(Unicode_AsUTF8, "PyUnicode_AsUTF8")
    PYFN(Err_Clear, "PyErr_Clear")
#undef PYFN
    py.ok = 1;
    return 1;
}

/* the instance whose Python slave is being created in this thread */
static __thread struct instance *pending;

/* Called by the slave while it is being created; 1 if the values are bound. */
__attribute__((visibility("default"))) int tfcosim_share(const struct tfcosim_shared *s)
{
    struct instance *w = pending;
    if (!w || !s || (s->version != 1u && s->version != SHARE_VERSION) || !s->n || !s->values || !s->flags)
        return 0;
    w->can_step = s->version >= 2u && python_api();   /* `step` is filled in after this call */
    w->shared = s;
    pending = NULL;
    return 1;
}

#define INNER(c) ((c) ? ((struct instance *)(c))->inner : NULL)

/* after a forwarded call: an error may have released the slave (and its values) */
static fmi2Status checked(fmi2Component c, fmi2Status st)
{
    if (st >= fmi2Error && c) ((struct instance *)c)->shared = NULL;
    return st;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!ensure_loaded()) {
        if (functions && functions->logger) {
            char text[ERR_LEN + 32];      /* formatted here: a logger that is not variadic gets the text */
            snprintf(text, sizeof text, "tfcosim FMU launcher: %s", load_error);
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal", text);
        }
        return NULL;
    }
    struct instance *w = calloc(1, sizeof *w);
    if (!w) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "tfcosim FMU launcher: out of memory");
        return NULL;
    }
    if (functions) w->cb = *functions;
    snprintf(w->name, sizeof w->name, "%s", instanceName ? instanceName : "");
    pending = w;
    w->inner = real.fmi2Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible,
                                    loggingOn);
    pending = NULL;
    if (!w->inner) {
        free(w);
        return NULL;
    }
    return w;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (!ensure_loaded()) return;
    if (c) ((struct instance *)c)->shared = NULL;
    real.fmi2FreeInstance(INNER(c));
    free(c);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (!ensure_loaded()) return fmi2Fatal;
    struct instance *w = c;
    const struct tfcosim_shared *s = w ? w->shared : NULL;
    if (s && w->can_step && s->reset) {
        int code = call_slave(w, s->reset, "fmi2Reset", 0, 0.0, 0.0);   /* 1, 0 or -1 */
        if (code == 1) {
            w->fast_valid = 0;
            return fmi2OK;
        }
        if (code < 0) {
            w->shared = NULL;
            w->fast_valid = 0;
            return fmi2Fatal;
        }
    }
    if (w) w->shared = NULL, w->fast_valid = 0;   /* pythonfmu replaces the slave: its values go */
    pending = w;
    fmi2Status st = real.fmi2Reset(INNER(c));
    pending = NULL;
    return checked(c, st);
}

/* 1 if every value reference of the call has a slot with `flag` */
static int all_flagged(const struct tfcosim_shared *s, const fmi2ValueReference vr[], size_t n, unsigned flag)
{
    const uint32_t size = s->n;
    const uint8_t *flags = s->flags;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= size || !(flags[vr[i]] & flag)) return 0;
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    const struct tfcosim_shared *s = c ? ((struct instance *)c)->shared : NULL;
    if (s && s->active && all_flagged(s, vr, n, SHARE_GET)) {
        const double *values = s->values;
        for (size_t i = 0; i < n; i++) v[i] = values[vr[i]];
        return fmi2OK;
    }
    if (!ensure_loaded()) return fmi2Fatal;
    return checked(c, real.fmi2GetReal(INNER(c), vr, n, v));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    const struct tfcosim_shared *s = c ? ((struct instance *)c)->shared : NULL;
    if (s && s->active && all_flagged(s, vr, n, SHARE_SET)) {
        double *values = s->values;
        for (size_t i = 0; i < n; i++) values[vr[i]] = v[i];
        return fmi2OK;
    }
    if (!ensure_loaded()) return fmi2Fatal;
    return checked(c, real.fmi2SetReal(INNER(c), vr, n, v));
}

/* the pending Python exception as a fatal message to the host; clears it */
static void report_exception(struct instance *w, const char *fn)
{
    void *type = NULL, *value = NULL, *tb = NULL;
    py.Err_Fetch(&type, &value, &tb);
    void *tname = type ? py.Object_GetAttrString(type, "__name__") : NULL;
    void *text = value ? py.Object_Str(value) : NULL;
    const char *a = tname ? py.Unicode_AsUTF8(tname) : NULL, *b = text ? py.Unicode_AsUTF8(text) : NULL;
    if (w->cb.logger) {
        /* formatted here, as pythonfmu passes its messages: a host logger that is not variadic
         * (e.g. a ctypes callback) gets the text itself */
        char text_buf[1024];
        snprintf(text_buf, sizeof text_buf, "tfcosim FMU launcher: %s: %s: %s", fn, a ? a : "exception",
                 b ? b : "");
        w->cb.logger(w->cb.componentEnvironment, w->name, fmi2Fatal, "logStatusFatal", text_buf);
    }
    if (py.Err_Occurred()) py.Err_Clear();
    void *objs[] = {tname, text, type, value, tb};
    for (size_t i = 0; i < sizeof objs / sizeof objs[0]; i++)
        if (objs[i]) py.DecRef(objs[i]);
}

/* fn(t, h) (`with_time`) or fn() of the slave, under the GIL: its int result, or -1 after an
 * exception (reported to the host as a fatal message of `label`) */
static int call_slave(struct instance *w, void *fn, const char *label, int with_time, double t, double h)
{
    int gil = py.GILState_Ensure();
    void *a = NULL, *b = NULL, *r = NULL;
    if (with_time) {
        a = py.Float_FromDouble(t);
        b = py.Float_FromDouble(h);
        if (a && b) r = py.Object_CallFunctionObjArgs(fn, a, b, NULL);
    } else {
        r = py.Object_CallFunctionObjArgs(fn, NULL);
    }
    if (a) py.DecRef(a);
    if (b) py.DecRef(b);
    long code = -1;
    if (r) {
        code = py.Long_AsLong(r);
        py.DecRef(r);
        if (code == -1 && py.Err_Occurred()) r = NULL;
    }
    if (!r) {
        report_exception(w, label);
        code = -1;
    }
    py.GILState_Release(gil);
    return (int)code;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    struct instance *w = c;
    const struct tfcosim_shared *s = w ? w->shared : NULL;
    if (s && s->active && w->can_step && s->step) {
        int code = call_slave(w, s->step, "fmi2DoStep", 1, t, h);   /* STEP_* or -1 */
        if (code == STEP_DONE || code == STEP_DONE_LOGGED) {
            if (code == STEP_DONE_LOGGED) real.fmi2GetReal(w->inner, NULL, 0, NULL);   /* drains the log queue */
            w->fast_valid = 1;
            w->fast_last = t + h;
            return fmi2OK;
        }
        if (code < 0) {
            w->shared = NULL;
            w->fast_valid = 0;
            return fmi2Fatal;
        }
        /* STEP_DECLINED: pythonfmu's own path refuses it, with its message and status */
    }
    if (!ensure_loaded()) return fmi2Fatal;
    if (w) w->fast_valid = 0;
    return checked(c, real.fmi2DoStep(INNER(c), t, h, no_prior));
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *v)
{
    struct instance *w = c;
    if (w && w->fast_valid && kind == fmi2LastSuccessfulTime && v) {
        *v = w->fast_last;
        return fmi2OK;
    }
    return ensure_loaded() ? checked(c, real.fmi2GetRealStatus(INNER(c), kind, v)) : fmi2Fatal;
}

#define FORWARD(name, params, args) \
    fmi2Status name params { return ensure_loaded() ? checked(c, real.name args) : fmi2Fatal; }

FORWARD(fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]),
        (INNER(c), on, n, cat))
FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                              fmi2Boolean sd, fmi2Real t1), (INNER(c), td, tol, t0, sd, t1))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (INNER(c)))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (INNER(c)))
FORWARD(fmi2Terminate, (fmi2Component c), (INNER(c)))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),
        (INNER(c), vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),
        (INNER(c), vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),
        (INNER(c), vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (INNER(c), vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (INNER(c), vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (INNER(c), vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (INNER(c), s))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (INNER(c), s))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (INNER(c), s))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (INNER(c), s, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size),
        (INNER(c), s, b, size))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s),
        (INNER(c), b, size, s))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference vu[], size_t nu,
                                       const fmi2ValueReference vk[], size_t nk, const fmi2Real dk[],
                                       fmi2Real du[]), (INNER(c), vu, nu, vk, nk, dk, du))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer order[], const fmi2Real v[]),
        (INNER(c), vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], fmi2Real v[]), (INNER(c), vr, n, order, v))
FORWARD(fmi2CancelStep, (fmi2Component c), (INNER(c)))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *v), (INNER(c), s, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *v), (INNER(c), s, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v), (INNER(c), s, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *v), (INNER(c), s, v))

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
 * A slave that does not share (pythonfmu's library alone, no launcher; the
 * environment variable TFCOSIM_FMU_NO_SHARE=1; an FMU not built by tfcosim)
 * leaves the binding empty: every call then goes to Python as before.
 */
#include <stdint.h>

#define SHARE_VERSION 1u
#define SHARE_GET 1u
#define SHARE_SET 2u

/* the layout the slave fills in (fmus/_share.py, class SharedHeader) */
struct tfcosim_shared {
    uint32_t version;        /* SHARE_VERSION */
    uint32_t n;              /* value references 0 .. n-1 have a slot */
    int32_t active;          /* 1: C may answer (written by the slave) */
    int32_t reserved;
    double *values;          /* n values, indexed by value reference */
    const uint8_t *flags;    /* n flags: SHARE_GET | SHARE_SET */
};

struct instance {
    fmi2Component inner;                  /* pythonfmu's component */
    const struct tfcosim_shared *shared;  /* NULL: everything goes to Python */
};

/* the instance whose Python slave is being created in this thread */
static __thread struct instance *pending;

/* Called by the slave while it is being created; 1 if the values are bound. */
__attribute__((visibility("default"))) int tfcosim_share(const struct tfcosim_shared *s)
{
    struct instance *w = pending;
    if (!w || !s || s->version != SHARE_VERSION || !s->n || !s->values || !s->flags) return 0;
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
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "tfcosim FMU launcher: %s", load_error);
        return NULL;
    }
    struct instance *w = calloc(1, sizeof *w);
    if (!w) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "tfcosim FMU launcher: out of memory");
        return NULL;
    }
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
    if (w) w->shared = NULL;             /* pythonfmu replaces the slave: its values go */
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
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior), (INNER(c), t, h, no_prior))
FORWARD(fmi2CancelStep, (fmi2Component c), (INNER(c)))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *v), (INNER(c), s, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *v), (INNER(c), s, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *v), (INNER(c), s, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v), (INNER(c), s, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *v), (INNER(c), s, v))

/* The chain drive FMU's entry points: pythonfmu's launcher behind the FMI 2.0
 * co-simulation functions, with the status of each call the Python side
 * refuses returned as the Python side gives it.
 *
 * pythonfmu's launcher (pythonfmu-export.so, beside this library) returns
 * fmi2Fatal for any Python exception and fmi2OK otherwise, so it cannot say
 * fmi2Error for a parameter or an input that is refused while the instance
 * stays usable.  The Python side (chain_model_py/fmu_slave.py) never raises:
 * it logs each refusal and keeps the call's status, which this library reads
 * after the call through fmi2GetInteger on a value reference outside the
 * model description (STATUS_REFERENCE) and returns.  Everything else is passed
 * through unchanged.  Built by `chain-model fmu` with the host's C compiler.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <dlfcn.h>
#include <pthread.h>
#include <limits.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define STATUS_REFERENCE 0x7FFFFFFFu
#define LAUNCHER "pythonfmu-export.so"

static void *launcher = NULL;
static char launcher_error[PATH_MAX + 256] = "";

/* The launcher beside this library, opened once. */
static void *open_launcher(void)
{
    Dl_info info;
    char path[PATH_MAX];
    char *slash;
    if (launcher != NULL) {
        return launcher;
    }
    if (dladdr((void *)&open_launcher, &info) == 0 || info.dli_fname == NULL) {
        snprintf(launcher_error, sizeof launcher_error, "cannot find the FMU's own library");
        return NULL;
    }
    snprintf(path, sizeof path, "%s", info.dli_fname);
    slash = strrchr(path, '/');
    snprintf(slash ? slash + 1 : path, sizeof path - (size_t)(slash ? slash + 1 - path : 0), "%s", LAUNCHER);
    launcher = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (launcher == NULL) {
        snprintf(launcher_error, sizeof launcher_error,
                 "cannot load %s (%s): the host process must hold a Python 3 (a Python host does; "
                 "elsewhere set LD_PRELOAD to libpython3.so)", path, dlerror());
    }
    return launcher;
}

static void *launcher_function(const char *name)
{
    void *handle = open_launcher();
    return handle == NULL ? NULL : dlsym(handle, name);
}

typedef fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);

/* The Python side's status of the call just made (fmi2OK if it cannot say). */
static fmi2Status refused(fmi2Component c, fmi2Status status)
{
    static GetInteger get = NULL;
    const fmi2ValueReference vr[1] = {STATUS_REFERENCE};
    fmi2Integer value[1] = {0};
    if (status != fmi2OK) {
        return status;
    }
    if (get == NULL) {
        get = (GetInteger)launcher_function("fmi2GetInteger");
    }
    if (get == NULL || get(c, vr, 1, value) != fmi2OK) {
        return fmi2OK;
    }
    return value[0] == fmi2Warning || value[0] == fmi2Error ? (fmi2Status)value[0] : fmi2OK;
}

/* A function passed through; CHECKED: its status then the Python side's. */
#define FORWARD(ret, fail, name, params, args)                                \
    ret name params                                                           \
    {                                                                         \
        static ret(*f) params = NULL;                                         \
        if (f == NULL) {                                                      \
            f = (ret(*) params)launcher_function(#name);                      \
        }                                                                     \
        if (f == NULL) {                                                      \
            return fail;                                                      \
        }                                                                     \
        return f args;                                                        \
    }
#define CHECKED(name, params, args)                                           \
    fmi2Status name params                                                    \
    {                                                                         \
        static fmi2Status(*f) params = NULL;                                  \
        if (f == NULL) {                                                      \
            f = (fmi2Status(*) params)launcher_function(#name);               \
        }                                                                     \
        if (f == NULL) {                                                      \
            return fmi2Fatal;                                                 \
        }                                                                     \
        return refused(c, f args);                                            \
    }

/* The drive's state is the core's objects, not its variables, which is all
 * pythonfmu's state functions would save: canGetAndSetFMUstate is false. */
#define NO_STATE(name, params)                                                \
    fmi2Status name params                                                    \
    {                                                                         \
        say(c, fmi2Error, #name ": the FMU cannot save or restore its state (canGetAndSetFMUstate is false)"); \
        return fmi2Error;                                                     \
    }

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }

/* Each instance's logger and name, for what this library says itself. */
typedef struct Instance {
    fmi2Component component;
    fmi2CallbackFunctions functions;
    char *name;
    struct Instance *next;
} Instance;
static Instance *instances = NULL;
static pthread_mutex_t instances_lock = PTHREAD_MUTEX_INITIALIZER;

static void say(fmi2Component c, fmi2Status status, const char *message)
{
    Instance *i;
    fmi2CallbackFunctions functions = {0};
    const char *name = "";
    pthread_mutex_lock(&instances_lock);
    for (i = instances; i != NULL; i = i->next) {
        if (i->component == c) {
            functions = i->functions;
            name = i->name;
            break;
        }
    }
    pthread_mutex_unlock(&instances_lock);
    /* The name lives until fmi2FreeInstance of c, which a host does not call during a call on c. */
    if (functions.logger != NULL) {
        functions.logger(functions.componentEnvironment, name, status,
                         status == fmi2Error ? "logStatusError" : "logStatusWarning", "%s", message);
    }
}

/* Whether a string is UTF-8 as Python decodes it (no overlong forms, no
 * surrogates, nothing past U+10FFFF), which the launcher needs. */
static int utf8(const unsigned char *s)
{
    while (*s) {
        unsigned char c = *s++, low = 0x80, high = 0xBF;
        int more;
        if (c < 0x80) {
            continue;
        }
        if (c >= 0xC2 && c <= 0xDF) {
            more = 1;
        } else if (c >= 0xE0 && c <= 0xEF) {
            more = 2;
            low = c == 0xE0 ? 0xA0 : 0x80;  /* overlong */
            high = c == 0xED ? 0x9F : 0xBF; /* surrogates */
        } else if (c >= 0xF0 && c <= 0xF4) {
            more = 3;
            low = c == 0xF0 ? 0x90 : 0x80;  /* overlong */
            high = c == 0xF4 ? 0x8F : 0xBF; /* past U+10FFFF */
        } else {
            return 0;
        }
        /* The terminator fails each test, so nothing past it is read. */
        if (*s < low || *s > high) {
            return 0;
        }
        for (s++, more--; more > 0; more--, s++) {
            if ((*s & 0xC0) != 0x80) {
                return 0;
            }
        }
    }
    return 1;
}

/* A file URI's path, percent-decoded into out (pythonfmu's launcher decodes
 * only %20, and crashes on the path it then cannot import from); 0 if the
 * URI is not a file URI or does not fit. */
static int file_path(const char *uri, char *out, size_t size)
{
    size_t n = 0;
    if (uri == NULL || strncmp(uri, "file:", 5) != 0) {
        return 0;
    }
    uri += 5;
    if (strncmp(uri, "//", 2) == 0) {
        uri += 2; /* file:///path, file://localhost/path */
        if (strncmp(uri, "localhost", 9) == 0) {
            uri += 9;
        }
    }
    for (; *uri && n + 1 < size; n++) {
        if (uri[0] == '%' && isxdigit((unsigned char)uri[1]) && isxdigit((unsigned char)uri[2])) {
            char digits[3] = {uri[1], uri[2], '\0'};
            out[n] = (char)strtol(digits, NULL, 16);
            if (out[n] == '\0') {
                return 0;
            }
            uri += 3;
        } else {
            out[n] = *uri++;
        }
    }
    out[n] = '\0';
    /* The launcher decodes %20 once more: a folder so named would be another. */
    return *uri == '\0' && strstr(out, "%20") == NULL;
}

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                     fmi2Boolean, fmi2Boolean);

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    static char path[PATH_MAX];
    static char resources[PATH_MAX + 8];
    static pthread_mutex_t location_lock = PTHREAD_MUTEX_INITIALIZER;
    Instantiate f = (Instantiate)launcher_function("fmi2Instantiate");
    fmi2Component c;
    Instance *i;
    const char *refused = f == NULL ? launcher_error : NULL;
    (void)loggingOn; /* see fmi2SetDebugLogging */
    pthread_mutex_lock(&location_lock);
    if (refused == NULL && !file_path(fmuResourceLocation, path, sizeof path)) {
        refused = "the resource location is not a file URI of a local folder";
    }
    if (refused != NULL) {
        pthread_mutex_unlock(&location_lock);
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError", "%s",
                              refused);
        }
        return NULL;
    }
    snprintf(resources, sizeof resources, "file://%s", path);
    c = f(instanceName, fmuType, fmuGUID, resources, functions, visible, 1);
    pthread_mutex_unlock(&location_lock);
    i = c == NULL || functions == NULL ? NULL : malloc(sizeof *i);
    if (i != NULL) {
        i->component = c;
        i->functions = *functions;
        i->name = strdup(instanceName != NULL ? instanceName : "");
        if (i->name == NULL) {
            free(i);
            return c; /* out of memory: this library's own refusals go unlogged, the launcher's do not */
        }
        pthread_mutex_lock(&instances_lock);
        i->next = instances;
        instances = i;
        pthread_mutex_unlock(&instances_lock);
    }
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    typedef void (*Free)(fmi2Component);
    Free f = (Free)launcher_function("fmi2FreeInstance");
    Instance **link, *gone = NULL;
    if (f != NULL) {
        f(c);
    }
    pthread_mutex_lock(&instances_lock);
    for (link = &instances; *link != NULL; link = &(*link)->next) {
        if ((*link)->component == c) {
            gone = *link;
            *link = gone->next;
            break;
        }
    }
    pthread_mutex_unlock(&instances_lock);
    if (gone != NULL) {
        free(gone->name);
        free(gone);
    }
}

/* The Python side logs only warnings and errors, which FMI 2.0 has an FMU
 * report whatever the debug logging; pythonfmu's launcher logs nothing with
 * it off, so it stays on (the categories still choose). */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    typedef fmi2Status (*SetDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    SetDebugLogging f = (SetDebugLogging)launcher_function("fmi2SetDebugLogging");
    (void)loggingOn;
    return f == NULL ? fmi2Error : f(c, 1, nCategories, categories);
}

FORWARD(fmi2Status, fmi2Error, fmi2SetupExperiment,
        (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
         fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
CHECKED(fmi2EnterInitializationMode, (fmi2Component c), (c))
CHECKED(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2Error, fmi2Terminate, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2Error, fmi2Reset, (fmi2Component c), (c))
CHECKED(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]),
        (c, vr, nvr, value))
CHECKED(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]),
        (c, vr, nvr, value))
CHECKED(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]),
        (c, vr, nvr, value))
CHECKED(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]),
        (c, vr, nvr, value))
CHECKED(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]),
        (c, vr, nvr, value))
CHECKED(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]),
        (c, vr, nvr, value))
CHECKED(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]),
        (c, vr, nvr, value))
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (value[k] == NULL || !utf8((const unsigned char *)value[k])) {
            say(c, fmi2Error, value[k] == NULL ? "fmi2SetString: a string is NULL; nothing set"
                                               : "fmi2SetString: a string is not UTF-8; nothing set");
            return fmi2Error;
        }
    }
    typedef fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
    static SetString f = NULL;
    if (f == NULL) {
        f = (SetString)launcher_function("fmi2SetString");
    }
    return f == NULL ? fmi2Fatal : refused(c, f(c, vr, nvr, value));
}
NO_STATE(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state))
NO_STATE(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state))
NO_STATE(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state))
NO_STATE(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size))
NO_STATE(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size))
NO_STATE(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *state))
FORWARD(fmi2Status, fmi2Error, fmi2GetDirectionalDerivative,
        (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
         const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]),
        (c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown))
FORWARD(fmi2Status, fmi2Error, fmi2SetRealInputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[],
         const fmi2Real value[]),
        (c, vr, nvr, order, value))
FORWARD(fmi2Status, fmi2Error, fmi2GetRealOutputDerivatives,
        (fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[]),
        (c, vr, nvr, order, value))
CHECKED(fmi2DoStep,
        (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
         fmi2Boolean noSetFMUStatePriorToCurrentPoint),
        (c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint))
FORWARD(fmi2Status, fmi2Error, fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2Status, fmi2Error, fmi2GetStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value),
        (c, s, value))
FORWARD(fmi2Status, fmi2Error, fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value),
        (c, s, value))
FORWARD(fmi2Status, fmi2Error, fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value),
        (c, s, value))
FORWARD(fmi2Status, fmi2Error, fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value),
        (c, s, value))
FORWARD(fmi2Status, fmi2Error, fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind s, fmi2String *value),
        (c, s, value))

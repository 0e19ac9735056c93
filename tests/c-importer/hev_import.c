/* hev_import: a small FMI 2.0 Co-Simulation importer in C99 for the tests (tests/test_windows.py).
 * It drives FMUs through the standard calling sequence from a plan file written by Python, so
 * the same run can be made on Linux (dlopen of the .so) and on Windows or under wine
 * (LoadLibraryW of the .dll), and the two recorded CSV files compared value by value.
 *
 *     hev_import PLAN OUT.csv
 *
 * Build (no dependency beyond the C library and fmi2_minimal.h next to this file):
 *
 *     gcc -std=c99 -O2 -Wall -Wextra -o hev_import hev_import.c -ldl -lm
 *     x86_64-w64-mingw32-gcc -std=c99 -O2 -Wall -Wextra -municode -o hev_import.exe hev_import.c
 *
 * Exit status: 0 when every command of the plan succeeded (with the statuses it expected),
 * 1 when an FMU call returned an unexpected status, a library could not be loaded or a
 * checkpoint replay differed, 2 for a bad command line or plan (nothing is run then: the whole
 * plan is checked before the first command is executed). Every failure is one line on stderr
 * naming the plan line, the instance, the call and the status; instances are freed and
 * libraries unloaded before exiting.
 *
 * Plan language
 * -------------
 * One command a line; empty lines and lines whose first token starts with '#' are ignored.
 * Tokens are separated by blanks; a token may be written in double quotes to hold blanks or be
 * empty ("" is the empty string); there are no escapes inside quotes (a token cannot hold a
 * double quote). Lines are at most 4095 bytes, the plan at most 1 MiB, names at most 63 bytes.
 * Numbers are C strtod numbers (decimal or hexadecimal, e.g. Python's repr() or float.hex(),
 * both read exactly); integers and value references are decimal.
 *
 *   load NAME LIBRARY GUID RESOURCE_URI
 *       Loads LIBRARY (dlopen / LoadLibraryExW with LOAD_WITH_ALTERED_SEARCH_PATH), resolves all
 *       34 fmi2 functions (an error names every missing one) and calls fmi2Instantiate(NAME,
 *       fmi2CoSimulation, GUID, RESOURCE_URI, callbacks, visible = false, loggingOn = true).
 *       RESOURCE_URI "-" passes NULL. The logger prints "[NAME] STATUS CATEGORY: MESSAGE" on
 *       stderr, STATUS one of ok, warning, discard, error, fatal, pending (the message formatted
 *       with vsnprintf, at most 8191 bytes); allocateMemory and freeMemory are calloc and free.
 *   setup NAME START STOP|-       fmi2SetupExperiment (no tolerance; "-" = no stop time).
 *   enter-init NAME               fmi2EnterInitializationMode.
 *   exit-init NAME                fmi2ExitInitializationMode.
 *   set NAME real|int|bool|string VR VALUE
 *                                 one fmi2SetXxx call (bool: true|false|1|0).
 *   connect FROM VR TO VR real|int|bool
 *                                 at every communication point of a run, TO's input VR gets
 *                                 FROM's output VR, right before TO steps (see "Coupling").
 *   record NAME real|int|bool VR COLUMN
 *                                 a column of OUT.csv (declared before the first run).
 *   order NAME...                 the order in which the instances step in a run (default: the
 *                                 order of their load commands).
 *   run T0 T1 H RECORD_EVERY      the master loop (see "Coupling"): N steps, N = (T1 - T0) / H
 *                                 rounded when within 1e-9 relative of a whole number, else
 *                                 rounded up; the step from t_i = T0 + i*H has size H, the last
 *                                 one T1 - t_(N-1). A row of OUT.csv is written at t_0 and every
 *                                 RECORD_EVERY steps and at the end (time T1). OUT.csv has the
 *                                 header "time,COLUMN,..." and Reals written with %.17g (exact
 *                                 when read back), Integers and Booleans as integers.
 *   checkpoint T_SAVE T_END       for the next run: at the communication point T_SAVE every
 *                                 stepping instance's state is taken (fmi2GetFMUstate), then
 *                                 serialized, deserialized into a second state, and that state
 *                                 serialized again (the bytes must be the same). At T_END every
 *                                 recorded value is kept as a snapshot; then each of the two
 *                                 states is restored (fmi2SetFMUstate) in turn and T_SAVE..T_END
 *                                 stepped again with the same coupling: the recorded values must
 *                                 then equal the snapshot bit for bit. The run then goes on from
 *                                 T_END (no rows are written during the replays).
 *   expect NAME STATUS            the next checked call on NAME must return STATUS (0-5 or ok,
 *                                 warning, discard, error, fatal, pending; "null" for an
 *                                 fmi2Instantiate that returns NULL). May precede NAME's load.
 *                                 After an expected fatal, no call is made on NAME any more
 *                                 except an explicit free; after an expected NULL from
 *                                 fmi2Instantiate, NAME's library stays loaded until free.
 *   step NAME T H                 one fmi2DoStep(T, H, noSetFMUStatePriorToCurrentPoint = true).
 *   terminate NAME                fmi2Terminate.
 *   free NAME                     fmi2FreeInstance and unloading of the library.
 * At the end of the plan (and on failure), instances still alive are freed (except those that
 * returned fmi2Fatal, which FMI 2.0 forbids to call) and the libraries unloaded.
 *
 * Coupling (the order of scripts/cosim.py)
 * ----------------------------------------
 * cosim.py couples the two FMUs Gauss-Seidel, the controller first. At each communication point
 * t (step h):
 *     plant outputs at t -> controller inputs -> controller doStep(t, h) -> controller outputs
 *     -> plant inputs (held over [t, t + h]) -> plant doStep(t, h)
 * and its result.csv row of t holds the plant at t with the commands the controller computed
 * from it (those the plant holds from t on). This importer does the same in general terms, with
 * "order controller plant" for the pair. At each communication point t_i of a run, for each
 * instance in the step order in turn:
 *   a. only for the last instance of the order, when the row of t_i is due: every recorded value
 *      is read (one fmi2GetXxx per instance and type) and the row written;
 *   b. the connections into the instance are applied: each source output is read as it is at
 *      that moment (a source later in the order still shows its values at t_i, one earlier in
 *      the order has already stepped, so it shows its response to t_i), one fmi2GetXxx per
 *      source and type, then one fmi2SetXxx per type on the instance;
 *   c. fmi2DoStep(t_i, h_i, noSetFMUStatePriorToCurrentPoint), the flag fmi2True except on the
 *      steps after a checkpoint's T_SAVE that a restore will still go back over.
 * For the pair: plant outputs -> controller inputs, controller doStep, [row], controller outputs
 * -> plant inputs, plant doStep: cosim.py's calls, in its order. After the last step the final
 * row is read (time T1).
 */
#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1 /* the C99 printf/strtod of mingw-w64 (exact %.17g and strtod) */
#define WIN32_LEAN_AND_MEAN
#include <fcntl.h>
#include <io.h>
#include <windows.h>
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <time.h>
#endif

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_minimal.h"

/* ---- limits ------------------------------------------------------------------------------ */
#define MAX_PLAN_BYTES (1L << 20)
#define MAX_LINE 4096
#define MAX_TOKENS 16
#define MAX_NAME 64
#define MAX_COLUMN 128
#define MAX_INSTANCES 16
#define MAX_CONNECTIONS 512
#define MAX_RECORDS 1024
#define MAX_EXPECT 16
#define MAX_LOG_MESSAGE 8192
#define MAX_STATE_BYTES ((size_t)1 << 30)

/* ---- the 34 functions -------------------------------------------------------------------- */
#define FMI2_FUNCTIONS(X)                                                                        \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(Instantiate) X(FreeInstance)          \
    X(SetupExperiment) X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate)         \
    X(Reset) X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger)        \
    X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate)                     \
    X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)                        \
    X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives)           \
    X(DoStep) X(CancelStep) X(GetStatus) X(GetRealStatus) X(GetIntegerStatus)                    \
    X(GetBooleanStatus) X(GetStringStatus)

typedef struct {
#define DECLARE(n) fmi2##n##TYPE *n;
    FMI2_FUNCTIONS(DECLARE)
#undef DECLARE
} Fmi2Api;

static const char *const FUNCTION_NAMES[] = {
#define NAME_OF(n) "fmi2" #n,
    FMI2_FUNCTIONS(NAME_OF)
#undef NAME_OF
};
#define N_FUNCTIONS ((int)(sizeof FUNCTION_NAMES / sizeof FUNCTION_NAMES[0]))
/* FMI 2.0 Co-Simulation has 34 functions: 25 common and 9 of Co-Simulation. */
typedef char fmi2_has_34_functions[N_FUNCTIONS == 34 ? 1 : -1];

/* ---- types ------------------------------------------------------------------------------- */
typedef enum { T_REAL, T_INT, T_BOOL, T_STRING } VarType;
static const char *const TYPE_NAMES[] = {"real", "int", "bool", "string"};

typedef struct {
    char name[MAX_NAME];
    int declared; /* a load command names it (pass 1) */
#ifdef _WIN32
    HMODULE lib;
#else
    void *lib;
#endif
    Fmi2Api api;
    fmi2CallbackFunctions callbacks;
    fmi2Component c;
    int fatal;          /* returned fmi2Fatal: no more calls but an explicit free */
    fmi2FMUstate saved; /* checkpoint: the state got at T_SAVE */
    fmi2FMUstate restored; /* checkpoint: the same, serialized and deserialized */
} Instance;

typedef struct {
    int from, to;
    fmi2ValueReference from_vr, to_vr;
    VarType type;
} Connection;

typedef struct {
    int inst;
    VarType type;
    fmi2ValueReference vr;
    char column[MAX_COLUMN];
} Record;

/* A recorded value (one of three types), compared bit for bit by the checkpoint. */
typedef union {
    fmi2Real r;
    fmi2Integer i;
} Value;

typedef struct {
    char name[MAX_NAME];
    int status; /* 0..5, or -1 for "instantiate returns NULL" */
} Expectation;

typedef struct {
    /* pass: 1 = check the plan only, 2 = execute */
    int pass;
    const char *plan_path;
    int line;
    Instance inst[MAX_INSTANCES];
    int n_inst;
    Connection conn[MAX_CONNECTIONS];
    int n_conn;
    Record rec[MAX_RECORDS];
    int n_rec;
    int order[MAX_INSTANCES];
    int n_order; /* 0 = load order */
    Expectation expect[MAX_EXPECT];
    int n_expect;
    int checkpoint_pending;
    double cp_save, cp_end;
    int header_written;
    FILE *out;
    long rows_written;
} Ctx;

static Ctx ctx;

/* ---- messages ---------------------------------------------------------------------------- */
static void plan_error(const char *fmt, ...) {
    va_list ap;
    fprintf(stderr, "hev_import: %s:%d: ", ctx.plan_path, ctx.line);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    fflush(stderr);
}

static void note(const char *fmt, ...) {
    va_list ap;
    fprintf(stderr, "hev_import: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    fflush(stderr);
}

static const char *status_name(int s) {
    static const char *const names[] = {"fmi2OK",    "fmi2Warning", "fmi2Discard",
                                        "fmi2Error", "fmi2Fatal",   "fmi2Pending"};
    return (s >= 0 && s <= 5) ? names[s] : "(not an fmi2Status)";
}

static const char *log_status_name(int s) {
    static const char *const names[] = {"ok", "warning", "discard", "error", "fatal", "pending"};
    return (s >= 0 && s <= 5) ? names[s] : "?";
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    char text[MAX_LOG_MESSAGE];
    va_list ap;
    int n;
    (void)env;
    text[0] = '\0';
    if (message != NULL) {
        va_start(ap, message);
        n = vsnprintf(text, sizeof text, message, ap);
        va_end(ap);
        if (n < 0)
            snprintf(text, sizeof text, "(message cannot be formatted: %s)", message);
        else if ((size_t)n >= sizeof text)
            memcpy(text + sizeof text - 4, "...", 4);
    }
    fprintf(stderr, "[%s] %s %s: %s\n", instance ? instance : "(NULL)",
            log_status_name((int)status), category ? category : "(NULL)", text);
    fflush(stderr);
}

static void *allocate_memory(size_t nobj, size_t size) {
    return calloc(nobj == 0 ? 1 : nobj, size == 0 ? 1 : size);
}

static void free_memory(void *obj) { free(obj); }

/* ---- status checks ----------------------------------------------------------------------- */
static int take_expectation(const char *name, int *status) {
    int i;
    for (i = 0; i < ctx.n_expect; i++) {
        if (strcmp(ctx.expect[i].name, name) == 0) {
            *status = ctx.expect[i].status;
            ctx.expect[i] = ctx.expect[--ctx.n_expect];
            return 1;
        }
    }
    return 0;
}

/* Checks the status of a call on `in`: 0 when it is what the plan wants (fmi2OK, or the
 * expected one), else 1 after a message. `what` describes the call. */
static int check(Instance *in, fmi2Status status, const char *what) {
    int want = fmi2OK;
    int expected = take_expectation(in->name, &want);
    if ((int)status == fmi2Fatal)
        in->fatal = 1;
    if ((int)status == want) {
        if (expected)
            note("%s:%d: %s: %s returned %s (%d), as expected", ctx.plan_path, ctx.line, in->name,
                 what, status_name(status), (int)status);
        return 0;
    }
    plan_error("%s: %s returned %s (%d)%s%s", in->name, what, status_name(status), (int)status,
               expected ? ", expected " : "", expected ? status_name(want) : "");
    return 1;
}

/* ---- parsing ----------------------------------------------------------------------------- */
static int parse_real(const char *s, double *out, const char *what) {
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(*out)) {
        plan_error("%s '%s' is not a finite number", what, s);
        return 1;
    }
    return 0;
}

static int parse_long(const char *s, long lo, long hi, long *out, const char *what) {
    char *end;
    errno = 0;
    *out = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || *out < lo || *out > hi) {
        plan_error("%s '%s' is not a whole number in [%ld, %ld]", what, s, lo, hi);
        return 1;
    }
    return 0;
}

static int parse_vr(const char *s, fmi2ValueReference *out) {
    char *end;
    unsigned long v;
    if (!isdigit((unsigned char)s[0])) {
        plan_error("value reference '%s' is not a whole number", s);
        return 1;
    }
    errno = 0;
    v = strtoul(s, &end, 10);
    if (*end != '\0' || errno == ERANGE || v > UINT_MAX) {
        plan_error("value reference '%s' is not a whole number in [0, %u]", s, UINT_MAX);
        return 1;
    }
    *out = (fmi2ValueReference)v;
    return 0;
}

static int parse_bool(const char *s, fmi2Boolean *out) {
    if (strcmp(s, "true") == 0 || strcmp(s, "1") == 0) {
        *out = fmi2True;
        return 0;
    }
    if (strcmp(s, "false") == 0 || strcmp(s, "0") == 0) {
        *out = fmi2False;
        return 0;
    }
    plan_error("Boolean '%s' is not true, false, 1 or 0", s);
    return 1;
}

static int parse_type(const char *s, int allow_string, VarType *out) {
    int i;
    for (i = 0; i < (allow_string ? 4 : 3); i++) {
        if (strcmp(s, TYPE_NAMES[i]) == 0) {
            *out = (VarType)i;
            return 0;
        }
    }
    plan_error("type '%s' is not one of real, int, bool%s", s, allow_string ? ", string" : "");
    return 1;
}

static int parse_status(const char *s, int *out) {
    static const char *const names[] = {"ok", "warning", "discard", "error", "fatal", "pending"};
    int i;
    if (strcmp(s, "null") == 0) {
        *out = -1;
        return 0;
    }
    for (i = 0; i < 6; i++) {
        if (strcmp(s, names[i]) == 0 || (s[0] == (char)('0' + i) && s[1] == '\0')) {
            *out = i;
            return 0;
        }
    }
    plan_error("status '%s' is not 0-5, ok, warning, discard, error, fatal, pending or null", s);
    return 1;
}

static int check_name(const char *s) {
    size_t i, n = strlen(s);
    if (n == 0 || n >= MAX_NAME) {
        plan_error("instance name '%s' must have 1 to %d characters", s, MAX_NAME - 1);
        return 1;
    }
    for (i = 0; i < n; i++) {
        if (!(isalnum((unsigned char)s[i]) || s[i] == '_' || s[i] == '-' || s[i] == '.')) {
            plan_error("instance name '%s' may only have letters, digits, '_', '-' and '.'", s);
            return 1;
        }
    }
    return 0;
}

/* The instance named `s`, declared by an earlier load; on pass 2 it must also be alive (loaded,
 * instantiated, not freed) unless `allow_dead`. -1 after a message otherwise. */
static int find_instance(const char *s, int allow_dead) {
    int i;
    for (i = 0; i < ctx.n_inst; i++) {
        if (strcmp(ctx.inst[i].name, s) == 0) {
            if (ctx.pass == 2 && !allow_dead && ctx.inst[i].c == NULL) {
                plan_error("instance '%s' is not instantiated (freed, or fmi2Instantiate failed)",
                           s);
                return -1;
            }
            if (ctx.pass == 2 && !allow_dead && ctx.inst[i].fatal) {
                plan_error("instance '%s' returned fmi2Fatal: no further call is allowed", s);
                return -1;
            }
            return i;
        }
    }
    plan_error("no instance '%s' is loaded before this line", s);
    return -1;
}

/* Splits `line` in place into tokens; returns the count, or -1 after a message. */
static int tokenize(char *line, char **tok) {
    int n = 0;
    char *p = line;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')
            p++;
        if (*p == '\0')
            return n;
        if (n == 0 && *p == '#')
            return 0;
        if (n == MAX_TOKENS) {
            plan_error("more than %d tokens", MAX_TOKENS);
            return -1;
        }
        if (*p == '"') {
            char *close = strchr(p + 1, '"');
            if (close == NULL) {
                plan_error("a quoted token is not closed");
                return -1;
            }
            tok[n++] = p + 1;
            *close = '\0';
            p = close + 1;
            if (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n') {
                plan_error("a quoted token must be followed by a blank");
                return -1;
            }
        } else {
            tok[n++] = p;
            while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n')
                p++;
            if (*p == '"')
                return plan_error("a double quote inside a token"), -1;
        }
        if (*p != '\0')
            *p++ = '\0';
    }
}

/* ---- libraries --------------------------------------------------------------------------- */
static void unload(Instance *in) {
    if (in->lib == NULL)
        return;
#ifdef _WIN32
    FreeLibrary(in->lib);
#else
    dlclose(in->lib);
#endif
    in->lib = NULL;
}

static int load_library(Instance *in, const char *path) {
    int i, missing = 0;
    char names[N_FUNCTIONS * 40];
    void **slots = (void **)&in->api; /* the struct is N_FUNCTIONS function pointers */
    names[0] = '\0';
#ifdef _WIN32
    {
        wchar_t wpath[MAX_LINE];
        if (MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, wpath, MAX_LINE) == 0) {
            plan_error("library path '%s' is not valid UTF-8 (or too long)", path);
            return 1;
        }
        in->lib = LoadLibraryExW(wpath, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
        if (in->lib == NULL) {
            DWORD code = GetLastError();
            char text[512] = "";
            FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code,
                           0, text, sizeof text, NULL);
            text[strcspn(text, "\r\n")] = '\0';
            plan_error("%s: LoadLibraryExW(%s) failed: GetLastError() = %lu (%s)%s", in->name, path,
                       (unsigned long)code, text,
                       code == ERROR_MOD_NOT_FOUND
                           ? "; 126 also means that a DLL it imports, or a function of one, is "
                             "missing"
                           : "");
            return 1;
        }
    }
#else
    in->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (in->lib == NULL) {
        const char *e = dlerror();
        plan_error("%s: dlopen(%s) failed: %s", in->name, path, e ? e : "(no dlerror text)");
        return 1;
    }
#endif
    if (sizeof(Fmi2Api) != N_FUNCTIONS * sizeof(void *)) {
        plan_error("internal: function table layout");
        return 1;
    }
    for (i = 0; i < N_FUNCTIONS; i++) {
        void *p;
#ifdef _WIN32
        FARPROC f = GetProcAddress(in->lib, FUNCTION_NAMES[i]);
        memcpy(&p, &f, sizeof p);
#else
        p = dlsym(in->lib, FUNCTION_NAMES[i]);
#endif
        memcpy(&slots[i], &p, sizeof p);
        if (p == NULL) {
            missing++;
            strcat(names, " ");
            strcat(names, FUNCTION_NAMES[i]);
        }
    }
    if (missing) {
        plan_error("%s: %s lacks %d of the 34 FMI 2.0 functions:%s", in->name, path, missing, names);
        unload(in);
        return 1;
    }
    return 0;
}

/* Frees an instance (unless fatal and not `force`) and unloads its library. */
static void release(Instance *in, int force) {
    if (in->c != NULL && (!in->fatal || force)) {
        if (in->saved)
            in->api.FreeFMUstate(in->c, &in->saved);
        if (in->restored)
            in->api.FreeFMUstate(in->c, &in->restored);
        in->api.FreeInstance(in->c);
        in->c = NULL;
    }
    if (in->c == NULL)
        unload(in);
}

static void release_all(void) {
    int i;
    for (i = ctx.n_inst - 1; i >= 0; i--)
        release(&ctx.inst[i], 0);
}

/* ---- the master loop --------------------------------------------------------------------- */
typedef struct {
    int n;           /* instances in step order */
    int idx[MAX_INSTANCES];
    /* per instance in step order and type (real, int, bool): the connections into it */
    int n_in[MAX_INSTANCES][3];
    int *in_conn[MAX_INSTANCES][3];
    fmi2ValueReference *to_vr[MAX_INSTANCES][3];
    Value *in_val[MAX_INSTANCES][3];
    fmi2ValueReference *tmp_vr;
    Value *tmp_val;
    int *tmp_pos;
    /* records per instance and type: positions in the row */
    int n_recs[MAX_INSTANCES][3];
    fmi2ValueReference *rec_vr[MAX_INSTANCES][3];
    int *rec_pos[MAX_INSTANCES][3];
    Value *rec_tmp;
    Value *row;      /* n_rec values */
    Value *snapshot; /* n_rec values */
} Loop;

static int get_values(Instance *in, VarType type, const fmi2ValueReference *vr, size_t n,
                      Value *out, double t) {
    fmi2Status s;
    char what[96];
    size_t i;
    if (n == 0)
        return 0;
    if (type == T_REAL) {
        fmi2Real v[MAX_RECORDS + MAX_CONNECTIONS];
        s = in->api.GetReal(in->c, vr, n, v);
        for (i = 0; i < n; i++)
            out[i].r = v[i];
        snprintf(what, sizeof what, "fmi2GetReal (%zu values, t = %.17g)", n, t);
    } else {
        fmi2Integer v[MAX_RECORDS + MAX_CONNECTIONS];
        s = type == T_INT ? in->api.GetInteger(in->c, vr, n, v)
                          : in->api.GetBoolean(in->c, vr, n, v);
        for (i = 0; i < n; i++)
            out[i].i = v[i];
        snprintf(what, sizeof what, "%s (%zu values, t = %.17g)",
                 type == T_INT ? "fmi2GetInteger" : "fmi2GetBoolean", n, t);
    }
    return check(in, s, what);
}

static int set_values(Instance *in, VarType type, const fmi2ValueReference *vr, size_t n,
                      const Value *val, double t) {
    fmi2Status s;
    char what[96];
    size_t i;
    if (n == 0)
        return 0;
    if (type == T_REAL) {
        fmi2Real v[MAX_CONNECTIONS];
        for (i = 0; i < n; i++)
            v[i] = val[i].r;
        s = in->api.SetReal(in->c, vr, n, v);
        snprintf(what, sizeof what, "fmi2SetReal (%zu inputs, t = %.17g)", n, t);
    } else {
        fmi2Integer v[MAX_CONNECTIONS];
        for (i = 0; i < n; i++)
            v[i] = val[i].i;
        s = type == T_INT ? in->api.SetInteger(in->c, vr, n, v)
                          : in->api.SetBoolean(in->c, vr, n, v);
        snprintf(what, sizeof what, "%s (%zu inputs, t = %.17g)",
                 type == T_INT ? "fmi2SetInteger" : "fmi2SetBoolean", n, t);
    }
    return check(in, s, what);
}

/* Reads every recorded value into `dst` (n_rec values in the records' order). */
static int read_records(Loop *L, Value *dst, double t) {
    int o, ty, j;
    for (o = 0; o < L->n; o++) {
        Instance *in = &ctx.inst[L->idx[o]];
        for (ty = 0; ty < 3; ty++) {
            int n = L->n_recs[o][ty];
            if (n == 0)
                continue;
            if (get_values(in, (VarType)ty, L->rec_vr[o][ty], (size_t)n, L->rec_tmp, t))
                return 1;
            for (j = 0; j < n; j++)
                dst[L->rec_pos[o][ty][j]] = L->rec_tmp[j];
        }
    }
    return 0;
}

static void write_header(void) {
    int j;
    fputs("time", ctx.out);
    for (j = 0; j < ctx.n_rec; j++)
        fprintf(ctx.out, ",%s", ctx.rec[j].column);
    fputc('\n', ctx.out);
    ctx.header_written = 1;
}

static void write_row(const Value *row, double t) {
    int j;
    fprintf(ctx.out, "%.17g", t);
    for (j = 0; j < ctx.n_rec; j++) {
        if (ctx.rec[j].type == T_REAL)
            fprintf(ctx.out, ",%.17g", row[j].r);
        else if (ctx.rec[j].type == T_INT)
            fprintf(ctx.out, ",%d", (int)row[j].i);
        else
            fprintf(ctx.out, ",%d", row[j].i != 0);
    }
    fputc('\n', ctx.out);
    ctx.rows_written++;
}

/* One communication step from t (size h); writes the row of t when `record`. `no_prior` is the
 * noSetFMUStatePriorToCurrentPoint argument: false while a saved state may still be restored. */
static int comm_step(Loop *L, double t, double h, int record, fmi2Boolean no_prior) {
    int o, ty, j, k;
    for (o = 0; o < L->n; o++) {
        Instance *in = &ctx.inst[L->idx[o]];
        fmi2Status s;
        if (record && o == L->n - 1) {
            if (read_records(L, L->row, t))
                return 1;
            write_row(L->row, t);
        }
        for (ty = 0; ty < 3; ty++) {
            int n = L->n_in[o][ty];
            if (n == 0)
                continue;
            /* one get per source: gather the connections of each source in turn */
            for (j = 0; j < n; j++)
                L->tmp_pos[j] = 0; /* 0 = not yet read */
            for (j = 0; j < n; j++) {
                int src, m = 0;
                if (L->tmp_pos[j])
                    continue;
                src = ctx.conn[L->in_conn[o][ty][j]].from;
                for (k = j; k < n; k++) {
                    const Connection *c = &ctx.conn[L->in_conn[o][ty][k]];
                    if (c->from == src && !L->tmp_pos[k]) {
                        L->tmp_vr[m++] = c->from_vr;
                        L->tmp_pos[k] = 1;
                    }
                }
                if (get_values(&ctx.inst[src], (VarType)ty, L->tmp_vr, (size_t)m, L->tmp_val, t))
                    return 1;
                m = 0;
                for (k = j; k < n; k++) {
                    const Connection *c = &ctx.conn[L->in_conn[o][ty][k]];
                    if (c->from == src && L->tmp_pos[k] == 1) {
                        L->in_val[o][ty][k] = L->tmp_val[m++];
                        L->tmp_pos[k] = 2;
                    }
                }
            }
            if (set_values(in, (VarType)ty, L->to_vr[o][ty], (size_t)n, L->in_val[o][ty], t))
                return 1;
        }
        s = in->api.DoStep(in->c, t, h, no_prior);
        if (s != fmi2OK || ctx.n_expect) {
            char what[96];
            snprintf(what, sizeof what, "fmi2DoStep(%.17g, %.17g)", t, h);
            if (check(in, s, what))
                return 1;
        }
    }
    return 0;
}

static void free_loop(Loop *L) {
    int o, ty;
    for (o = 0; o < MAX_INSTANCES; o++)
        for (ty = 0; ty < 3; ty++) {
            free(L->in_conn[o][ty]);
            free(L->to_vr[o][ty]);
            free(L->in_val[o][ty]);
            free(L->rec_vr[o][ty]);
            free(L->rec_pos[o][ty]);
        }
    free(L->tmp_vr);
    free(L->tmp_val);
    free(L->tmp_pos);
    free(L->rec_tmp);
    free(L->row);
    free(L->snapshot);
}

static int build_loop(Loop *L) {
    int i, o, ty, j;
    memset(L, 0, sizeof *L);
    if (ctx.n_order) {
        for (i = 0; i < ctx.n_order; i++)
            L->idx[L->n++] = ctx.order[i];
    } else {
        for (i = 0; i < ctx.n_inst; i++)
            if (ctx.inst[i].c != NULL && !ctx.inst[i].fatal)
                L->idx[L->n++] = i;
    }
    if (L->n == 0) {
        plan_error("run: no instance to step");
        return 1;
    }
    for (o = 0; o < L->n; o++) {
        Instance *in = &ctx.inst[L->idx[o]];
        if (in->c == NULL || in->fatal) {
            plan_error("run: instance '%s' is not alive", in->name);
            return 1;
        }
    }
    for (i = 0; i < ctx.n_conn; i++) {
        int in_order = 0, from_alive = 0;
        for (o = 0; o < L->n; o++) {
            in_order |= L->idx[o] == ctx.conn[i].to;
            from_alive |= L->idx[o] == ctx.conn[i].from;
        }
        if (!in_order || !from_alive) {
            plan_error("run: a connection %s -> %s involves an instance that does not step",
                       ctx.inst[ctx.conn[i].from].name, ctx.inst[ctx.conn[i].to].name);
            return 1;
        }
    }
    for (i = 0; i < ctx.n_rec; i++) {
        int found = 0;
        for (o = 0; o < L->n; o++)
            found |= L->idx[o] == ctx.rec[i].inst;
        if (!found) {
            plan_error("run: column '%s' records instance '%s', which does not step",
                       ctx.rec[i].column, ctx.inst[ctx.rec[i].inst].name);
            return 1;
        }
    }
    for (o = 0; o < L->n; o++) {
        for (ty = 0; ty < 3; ty++) {
            int nc = 0, nr = 0;
            L->in_conn[o][ty] = calloc((size_t)ctx.n_conn + 1, sizeof(int));
            L->to_vr[o][ty] = calloc((size_t)ctx.n_conn + 1, sizeof(fmi2ValueReference));
            L->in_val[o][ty] = calloc((size_t)ctx.n_conn + 1, sizeof(Value));
            L->rec_vr[o][ty] = calloc((size_t)ctx.n_rec + 1, sizeof(fmi2ValueReference));
            L->rec_pos[o][ty] = calloc((size_t)ctx.n_rec + 1, sizeof(int));
            if (!L->in_conn[o][ty] || !L->to_vr[o][ty] || !L->in_val[o][ty] ||
                !L->rec_vr[o][ty] || !L->rec_pos[o][ty]) {
                plan_error("out of memory");
                return 1;
            }
            for (j = 0; j < ctx.n_conn; j++) {
                if (ctx.conn[j].to == L->idx[o] && (int)ctx.conn[j].type == ty) {
                    L->in_conn[o][ty][nc] = j;
                    L->to_vr[o][ty][nc] = ctx.conn[j].to_vr;
                    nc++;
                }
            }
            for (j = 0; j < ctx.n_rec; j++) {
                if (ctx.rec[j].inst == L->idx[o] && (int)ctx.rec[j].type == ty) {
                    L->rec_vr[o][ty][nr] = ctx.rec[j].vr;
                    L->rec_pos[o][ty][nr] = j;
                    nr++;
                }
            }
            L->n_in[o][ty] = nc;
            L->n_recs[o][ty] = nr;
        }
    }
    L->tmp_vr = calloc((size_t)ctx.n_conn + 1, sizeof(fmi2ValueReference));
    L->tmp_val = calloc((size_t)ctx.n_conn + 1, sizeof(Value));
    L->tmp_pos = calloc((size_t)ctx.n_conn + 1, sizeof(int));
    L->rec_tmp = calloc((size_t)ctx.n_rec + 1, sizeof(Value));
    L->row = calloc((size_t)ctx.n_rec + 1, sizeof(Value));
    L->snapshot = calloc((size_t)ctx.n_rec + 1, sizeof(Value));
    if (!L->tmp_vr || !L->tmp_val || !L->tmp_pos || !L->rec_tmp || !L->row || !L->snapshot) {
        plan_error("out of memory");
        return 1;
    }
    return 0;
}

/* Index i with t0 + i*h equal to t (within 1e-9 of a step), or -1. */
static long point_index(double t0, double h, double t, long n) {
    double x = (t - t0) / h;
    double r = floor(x + 0.5);
    if (fabs(x - r) > 1e-9 * (fabs(x) > 1 ? fabs(x) : 1) || r < 0 || r > (double)n)
        return -1;
    return (long)r;
}

static int save_states(Loop *L, double t) {
    int o;
    for (o = 0; o < L->n; o++) {
        Instance *in = &ctx.inst[L->idx[o]];
        size_t size = 0, size2 = 0;
        fmi2Byte *bytes, *again;
        char what[96];
        snprintf(what, sizeof what, "fmi2GetFMUstate (t = %.17g)", t);
        if (check(in, in->api.GetFMUstate(in->c, &in->saved), what))
            return 1;
        if (check(in, in->api.SerializedFMUstateSize(in->c, in->saved, &size),
                  "fmi2SerializedFMUstateSize"))
            return 1;
        if (size == 0 || size > MAX_STATE_BYTES) {
            plan_error("%s: fmi2SerializedFMUstateSize gave %zu bytes", in->name, size);
            return 1;
        }
        bytes = malloc(size);
        again = malloc(size);
        if (!bytes || !again) {
            free(bytes);
            free(again);
            plan_error("out of memory for a state of %zu bytes", size);
            return 1;
        }
        if (check(in, in->api.SerializeFMUstate(in->c, in->saved, bytes, size),
                  "fmi2SerializeFMUstate") ||
            check(in, in->api.DeSerializeFMUstate(in->c, bytes, size, &in->restored),
                  "fmi2DeSerializeFMUstate") ||
            check(in, in->api.SerializedFMUstateSize(in->c, in->restored, &size2),
                  "fmi2SerializedFMUstateSize (deserialized state)")) {
            free(bytes);
            free(again);
            return 1;
        }
        if (size2 != size) {
            plan_error("%s: the deserialized state serializes to %zu bytes, the original to %zu",
                       in->name, size2, size);
            free(bytes);
            free(again);
            return 1;
        }
        if (check(in, in->api.SerializeFMUstate(in->c, in->restored, again, size),
                  "fmi2SerializeFMUstate (deserialized state)")) {
            free(bytes);
            free(again);
            return 1;
        }
        if (memcmp(bytes, again, size) != 0) {
            plan_error("%s: the deserialized state serializes to other bytes than the original",
                       in->name);
            free(bytes);
            free(again);
            return 1;
        }
        note("checkpoint: %s: state at t = %.17g saved, %zu bytes serialized and deserialized",
             in->name, t, size);
        free(bytes);
        free(again);
    }
    return 0;
}

static int replay(Loop *L, int which, long k_save, long k_end, long n, double t0, double h,
                  double t1) {
    int o, j;
    long k;
    for (o = 0; o < L->n; o++) {
        Instance *in = &ctx.inst[L->idx[o]];
        char what[96];
        snprintf(what, sizeof what, "fmi2SetFMUstate (%s state)",
                 which ? "deserialized" : "saved");
        if (check(in, in->api.SetFMUstate(in->c, which ? in->restored : in->saved), what))
            return 1;
    }
    for (k = k_save; k < k_end; k++) {
        double t = t0 + (double)k * h;
        double hk = k < n - 1 ? h : t1 - t;
        if (comm_step(L, t, hk, 0, which ? fmi2True : fmi2False))
            return 1;
    }
    {
        double t_end = k_end < n ? t0 + (double)k_end * h : t1;
        if (read_records(L, L->row, t_end))
            return 1;
        for (j = 0; j < ctx.n_rec; j++) {
            int same = ctx.rec[j].type == T_REAL
                           ? memcmp(&L->row[j].r, &L->snapshot[j].r, sizeof(fmi2Real)) == 0
                           : L->row[j].i == L->snapshot[j].i;
            if (!same) {
                if (ctx.rec[j].type == T_REAL)
                    plan_error("checkpoint: after restoring the %s state at t = %.17g, column %s "
                               "at t = %.17g is %.17g, was %.17g",
                               which ? "deserialized" : "saved", t0 + (double)k_save * h,
                               ctx.rec[j].column, t_end, L->row[j].r, L->snapshot[j].r);
                else
                    plan_error("checkpoint: after restoring the %s state at t = %.17g, column %s "
                               "at t = %.17g is %d, was %d",
                               which ? "deserialized" : "saved", t0 + (double)k_save * h,
                               ctx.rec[j].column, t_end, (int)L->row[j].i,
                               (int)L->snapshot[j].i);
                return 1;
            }
        }
        note("checkpoint: the %s states replayed %.17g .. %.17g: all %d recorded values "
             "bit-identical",
             which ? "deserialized" : "saved", t0 + (double)k_save * h, t_end, ctx.n_rec);
    }
    return 0;
}

static double wall_seconds(void) {
#ifdef _WIN32
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
#endif
}

static long step_count(double t0, double t1, double h) {
    double x = (t1 - t0) / h;
    double r = floor(x + 0.5);
    if (fabs(x - r) <= 1e-9 * (x > 1 ? x : 1))
        return (long)r;
    return (long)ceil(x);
}

static int run(double t0, double t1, double h, long every) {
    Loop L;
    long n = step_count(t0, t1, h), k, k_save = -1, k_end = -1;
    int cp = ctx.checkpoint_pending, fail = 0, o;
    double start = wall_seconds();
    ctx.checkpoint_pending = 0;
    if (build_loop(&L)) {
        free_loop(&L);
        return 1;
    }
    if (cp) {
        k_save = point_index(t0, h, ctx.cp_save, n);
        k_end = point_index(t0, h, ctx.cp_end, n);
        if (k_save < 0 || k_end < 0 || k_end <= k_save) {
            plan_error("checkpoint %.17g %.17g: not two communication points of this run "
                       "(%.17g + i * %.17g, i = 0..%ld) in increasing order",
                       ctx.cp_save, ctx.cp_end, t0, h, n);
            free_loop(&L);
            return 1;
        }
    }
    if (!ctx.header_written)
        write_header();
    for (k = 0;; k++) {
        double t = t0 + (double)k * h;
        if (k == k_save && save_states(&L, t)) {
            fail = 1;
            break;
        }
        if (k == k_end) {
            double t_end = k < n ? t : t1;
            int which;
            if (read_records(&L, L.snapshot, t_end)) {
                fail = 1;
                break;
            }
            for (which = 0; which < 2 && !fail; which++)
                fail = replay(&L, which, k_save, k_end, n, t0, h, t1);
            for (o = 0; o < L.n; o++) {
                Instance *in = &ctx.inst[L.idx[o]];
                if (in->saved)
                    in->api.FreeFMUstate(in->c, &in->saved);
                if (in->restored)
                    in->api.FreeFMUstate(in->c, &in->restored);
            }
            if (fail)
                break;
        }
        if (k == n)
            break;
        if (comm_step(&L, t, k < n - 1 ? h : t1 - t, k % every == 0,
                      (k >= k_save && k < k_end) ? fmi2False : fmi2True)) {
            fail = 1;
            break;
        }
    }
    if (!fail) {
        if (read_records(&L, L.row, t1))
            fail = 1;
        else
            write_row(L.row, t1);
    }
    fflush(ctx.out);
    if (!fail)
        note("run %.17g .. %.17g s: %ld steps of %.17g s, %d instances, %.3f s wall", t0, t1, n, h,
             L.n, wall_seconds() - start);
    free_loop(&L);
    return fail;
}

/* ---- commands ---------------------------------------------------------------------------- */
static int arity(char **tok, int n, int want, const char *usage) {
    if (n != want) {
        plan_error("%s takes %d arguments: %s", tok[0], want - 1, usage);
        return 1;
    }
    return 0;
}

/* Each cmd_* checks (pass 1) or executes (pass 2) one command.
   0 = fine, 1 = run failure, 2 = bad plan. */
static int cmd_load(char **tok, int n) {
    Instance *in;
    int i;
    if (arity(tok, n, 5, "load NAME LIBRARY GUID RESOURCE_URI") || check_name(tok[1]))
        return 2;
    for (i = 0; i < ctx.n_inst; i++) {
        if (strcmp(ctx.inst[i].name, tok[1]) == 0) {
            plan_error("instance '%s' is loaded twice", tok[1]);
            return 2;
        }
    }
    if (ctx.n_inst == MAX_INSTANCES) {
        plan_error("more than %d instances", MAX_INSTANCES);
        return 2;
    }
    in = &ctx.inst[ctx.n_inst++];
    memset(in, 0, sizeof *in);
    strcpy(in->name, tok[1]);
    in->declared = 1;
    if (ctx.pass == 1)
        return 0;
    if (load_library(in, tok[2]))
        return 1;
    {
        int want = fmi2OK, expected = take_expectation(in->name, &want);
        in->callbacks.logger = logger;
        in->callbacks.allocateMemory = allocate_memory;
        in->callbacks.freeMemory = free_memory;
        in->callbacks.stepFinished = NULL;
        in->callbacks.componentEnvironment = in;
        in->c = in->api.Instantiate(in->name, fmi2CoSimulation, tok[3],
                                    strcmp(tok[4], "-") == 0 ? NULL : tok[4], &in->callbacks,
                                    fmi2False, fmi2True);
        if (in->c == NULL && want == -1) {
            note("%s:%d: %s: fmi2Instantiate returned NULL, as expected", ctx.plan_path,
                 ctx.line, in->name);
            return 0;
        }
        if (in->c == NULL) {
            plan_error("%s: fmi2Instantiate(%s, GUID %s, resources %s) returned NULL",
                       in->name, in->name, tok[3], tok[4]);
            return 1;
        }
        if (expected && want != fmi2OK) {
            plan_error("%s: fmi2Instantiate returned an instance, expected %s", in->name,
                       want == -1 ? "NULL" : status_name(want));
            return 1;
        }
        return 0;
    }
}

static int cmd_setup(char **tok, int n) {
    double start, stop = 0;
    int idx, has_stop;
    if (arity(tok, n, 4, "setup NAME START STOP|-") || parse_real(tok[2], &start, "START"))
        return 2;
    has_stop = strcmp(tok[3], "-") != 0;
    if (has_stop && parse_real(tok[3], &stop, "STOP"))
        return 2;
    if ((idx = find_instance(tok[1], 0)) < 0)
        return 2;
    if (ctx.pass == 1)
        return 0;
    return check(&ctx.inst[idx],
                 ctx.inst[idx].api.SetupExperiment(ctx.inst[idx].c, fmi2False, 0.0, start,
                                                   has_stop ? fmi2True : fmi2False, stop),
                 "fmi2SetupExperiment");
}

/* Shared by enter-init, exit-init and terminate: checks the arguments and, on pass 2, returns
   the live instance through *in. Returns 0 with *in == NULL on pass 1. */
static int lifecycle_instance(char **tok, int n, Instance **in) {
    int idx;
    *in = NULL;
    if (arity(tok, n, 2, "NAME"))
        return 2;
    if ((idx = find_instance(tok[1], 0)) < 0)
        return 2;
    if (ctx.pass == 1)
        return 0;
    *in = &ctx.inst[idx];
    return 0;
}

static int cmd_enter_init(char **tok, int n) {
    Instance *in;
    int result = lifecycle_instance(tok, n, &in);
    if (result || in == NULL)
        return result;
    return check(in, in->api.EnterInitializationMode(in->c), "fmi2EnterInitializationMode");
}

static int cmd_exit_init(char **tok, int n) {
    Instance *in;
    int result = lifecycle_instance(tok, n, &in);
    if (result || in == NULL)
        return result;
    return check(in, in->api.ExitInitializationMode(in->c), "fmi2ExitInitializationMode");
}

static int cmd_terminate(char **tok, int n) {
    Instance *in;
    int result = lifecycle_instance(tok, n, &in);
    if (result || in == NULL)
        return result;
    return check(in, in->api.Terminate(in->c), "fmi2Terminate");
}

static int cmd_free(char **tok, int n) {
    int idx;
    if (arity(tok, n, 2, "free NAME"))
        return 2;
    if ((idx = find_instance(tok[1], 1)) < 0)
        return 2;
    if (ctx.pass == 2)
        release(&ctx.inst[idx], 1);
    return 0;
}

static int cmd_set(char **tok, int n) {
    VarType type;
    fmi2ValueReference vr;
    int idx;
    double r = 0;
    long l = 0;
    fmi2Boolean b = 0;
    Instance *in;
    fmi2Status s;
    char what[MAX_LINE + 64];
    if (arity(tok, n, 5, "set NAME real|int|bool|string VR VALUE") ||
        parse_type(tok[2], 1, &type) || parse_vr(tok[3], &vr))
        return 2;
    if ((type == T_REAL && parse_real(tok[4], &r, "value")) ||
        (type == T_INT && parse_long(tok[4], INT_MIN, INT_MAX, &l, "value")) ||
        (type == T_BOOL && parse_bool(tok[4], &b)))
        return 2;
    if ((idx = find_instance(tok[1], 0)) < 0)
        return 2;
    if (ctx.pass == 1)
        return 0;
    in = &ctx.inst[idx];
    if (type == T_REAL) {
        fmi2Real v = r;
        s = in->api.SetReal(in->c, &vr, 1, &v);
    } else if (type == T_INT) {
        fmi2Integer v = (fmi2Integer)l;
        s = in->api.SetInteger(in->c, &vr, 1, &v);
    } else if (type == T_BOOL) {
        s = in->api.SetBoolean(in->c, &vr, 1, &b);
    } else {
        fmi2String v = tok[4];
        s = in->api.SetString(in->c, &vr, 1, &v);
    }
    snprintf(what, sizeof what, "fmi2Set%s(vr %u = %s)",
             type == T_REAL ? "Real" : type == T_INT ? "Integer" : type == T_BOOL ? "Boolean" : "String",
             vr, tok[4]);
    return check(in, s, what);
}

static int cmd_connect(char **tok, int n) {
    Connection c;
    int i;
    if (arity(tok, n, 6, "connect FROM VR TO VR real|int|bool") || parse_vr(tok[2], &c.from_vr) ||
        parse_vr(tok[4], &c.to_vr) || parse_type(tok[5], 0, &c.type))
        return 2;
    if ((c.from = find_instance(tok[1], 1)) < 0 || (c.to = find_instance(tok[3], 1)) < 0)
        return 2;
    if (c.from == c.to) {
        plan_error("connect: an instance cannot drive itself");
        return 2;
    }
    for (i = 0; i < ctx.n_conn; i++) {
        if (ctx.conn[i].to == c.to && ctx.conn[i].to_vr == c.to_vr &&
            ctx.conn[i].type == c.type) {
            plan_error("connect: %s %s input %u is already connected", tok[3], tok[5], c.to_vr);
            return 2;
        }
    }
    if (ctx.n_conn == MAX_CONNECTIONS) {
        plan_error("more than %d connections", MAX_CONNECTIONS);
        return 2;
    }
    ctx.conn[ctx.n_conn++] = c;
    return 0;
}

static int cmd_record(char **tok, int n) {
    Record r;
    size_t len;
    int i;
    if (arity(tok, n, 5, "record NAME real|int|bool VR COLUMN") ||
        parse_type(tok[2], 0, &r.type) || parse_vr(tok[3], &r.vr))
        return 2;
    len = strlen(tok[4]);
    if (len == 0 || len >= MAX_COLUMN || strpbrk(tok[4], ",\"") != NULL) {
        plan_error("column '%s' must have 1 to %d characters and no comma or quote", tok[4],
                   MAX_COLUMN - 1);
        return 2;
    }
    if ((r.inst = find_instance(tok[1], 1)) < 0)
        return 2;
    if (ctx.header_written) {
        plan_error("record after the first run (the CSV header is written)");
        return 2;
    }
    for (i = 0; i < ctx.n_rec; i++) {
        if (strcmp(ctx.rec[i].column, tok[4]) == 0) {
            plan_error("column '%s' is recorded twice", tok[4]);
            return 2;
        }
    }
    if (ctx.n_rec == MAX_RECORDS) {
        plan_error("more than %d recorded columns", MAX_RECORDS);
        return 2;
    }
    strcpy(r.column, tok[4]);
    ctx.rec[ctx.n_rec++] = r;
    return 0;
}

static int cmd_order(char **tok, int n) {
    int i, j, idx;
    if (n < 2) {
        plan_error("order takes at least one instance name");
        return 2;
    }
    ctx.n_order = 0;
    for (i = 1; i < n; i++) {
        if ((idx = find_instance(tok[i], 1)) < 0)
            return 2;
        for (j = 0; j < ctx.n_order; j++) {
            if (ctx.order[j] == idx) {
                plan_error("order names '%s' twice", tok[i]);
                return 2;
            }
        }
        ctx.order[ctx.n_order++] = idx;
    }
    return 0;
}

static int cmd_run(char **tok, int n) {
    double t0, t1, h;
    long every;
    if (arity(tok, n, 5, "run T0 T1 H RECORD_EVERY") || parse_real(tok[1], &t0, "T0") ||
        parse_real(tok[2], &t1, "T1") || parse_real(tok[3], &h, "H") ||
        parse_long(tok[4], 1, LONG_MAX, &every, "RECORD_EVERY"))
        return 2;
    if (!(h > 0) || !(t1 > t0) || (t1 - t0) / h > 1e9) {
        plan_error("run: need T1 > T0, H > 0 and at most 1e9 steps");
        return 2;
    }
    if (ctx.checkpoint_pending && ctx.pass == 1) {
        if (!(ctx.cp_save >= t0 && ctx.cp_end <= t1)) {
            plan_error("run: the checkpoint %.17g .. %.17g is not inside %.17g .. %.17g",
                       ctx.cp_save, ctx.cp_end, t0, t1);
            return 2;
        }
        ctx.checkpoint_pending = 0;
    }
    if (ctx.pass == 1) {
        ctx.header_written = 1;
        return 0;
    }
    return run(t0, t1, h, every);
}

static int cmd_checkpoint(char **tok, int n) {
    if (arity(tok, n, 3, "checkpoint T_SAVE T_END") ||
        parse_real(tok[1], &ctx.cp_save, "T_SAVE") || parse_real(tok[2], &ctx.cp_end, "T_END"))
        return 2;
    if (!(ctx.cp_end > ctx.cp_save)) {
        plan_error("checkpoint: T_END must be after T_SAVE");
        return 2;
    }
    ctx.checkpoint_pending = 1;
    return 0;
}

static int cmd_expect(char **tok, int n) {
    int i, status;
    if (arity(tok, n, 3, "expect NAME STATUS") || check_name(tok[1]) ||
        parse_status(tok[2], &status))
        return 2;
    for (i = 0; i < ctx.n_expect; i++) {
        if (strcmp(ctx.expect[i].name, tok[1]) == 0) {
            plan_error("expect: '%s' already has an expectation that no call consumed", tok[1]);
            return 2;
        }
    }
    if (ctx.n_expect == MAX_EXPECT) {
        plan_error("more than %d pending expectations", MAX_EXPECT);
        return 2;
    }
    if (ctx.pass == 1)
        return 0; /* consumed by calls only on pass 2 */
    strcpy(ctx.expect[ctx.n_expect].name, tok[1]);
    ctx.expect[ctx.n_expect++].status = status;
    return 0;
}

static int cmd_step(char **tok, int n) {
    double t, h;
    int idx;
    char what[96];
    if (arity(tok, n, 4, "step NAME T H") || parse_real(tok[2], &t, "T") ||
        parse_real(tok[3], &h, "H"))
        return 2;
    if ((idx = find_instance(tok[1], 0)) < 0)
        return 2;
    if (ctx.pass == 1)
        return 0;
    snprintf(what, sizeof what, "fmi2DoStep(%.17g, %.17g)", t, h);
    return check(&ctx.inst[idx], ctx.inst[idx].api.DoStep(ctx.inst[idx].c, t, h, fmi2True),
                 what);
}

typedef struct {
    const char *name;
    int (*fn)(char **tok, int n);
} CommandEntry;

static const CommandEntry COMMANDS[] = {
    {"load", cmd_load},
    {"setup", cmd_setup},
    {"enter-init", cmd_enter_init},
    {"exit-init", cmd_exit_init},
    {"set", cmd_set},
    {"connect", cmd_connect},
    {"record", cmd_record},
    {"order", cmd_order},
    {"run", cmd_run},
    {"checkpoint", cmd_checkpoint},
    {"expect", cmd_expect},
    {"step", cmd_step},
    {"terminate", cmd_terminate},
    {"free", cmd_free},
};

/* Checks (pass 1) or executes (pass 2) one command. 0 = fine, 1 = run failure, 2 = bad plan. */
static int command(char **tok, int n) {
    size_t i;
    for (i = 0; i < sizeof COMMANDS / sizeof COMMANDS[0]; i++) {
        if (strcmp(tok[0], COMMANDS[i].name) == 0)
            return COMMANDS[i].fn(tok, n);
    }
    plan_error("unknown command '%s' (load, setup, enter-init, exit-init, set, connect, record, "
               "order, run, checkpoint, expect, step, terminate, free)",
               tok[0]);
    return 2;
}

/* Runs every line of the plan text through `command` on the current pass. */
static int run_plan(char *text) {
    char *line = text, *next;
    char buf[MAX_LINE];
    char *tok[MAX_TOKENS];
    int result;
    ctx.line = 0;
    for (; line != NULL && *line != '\0'; line = next) {
        size_t len;
        int n;
        ctx.line++;
        next = strchr(line, '\n');
        len = next ? (size_t)(next - line) : strlen(line);
        if (next)
            next++;
        if (len >= MAX_LINE) {
            plan_error("line longer than %d bytes", MAX_LINE - 1);
            return 2;
        }
        memcpy(buf, line, len);
        buf[len] = '\0';
        n = tokenize(buf, tok);
        if (n < 0)
            return 2;
        if (n == 0)
            continue;
        result = command(tok, n);
        if (result)
            return result;
    }
    if (ctx.pass == 2 && ctx.n_expect) {
        plan_error("end of plan: the expectation for '%s' (%s) was never met by a call",
                   ctx.expect[0].name,
                   ctx.expect[0].status < 0 ? "NULL" : status_name(ctx.expect[0].status));
        return 1;
    }
    return 0;
}

static char *read_plan(FILE *f, const char *path) {
    char *text = malloc((size_t)MAX_PLAN_BYTES + 1);
    size_t n;
    if (text == NULL) {
        note("out of memory");
        return NULL;
    }
    n = fread(text, 1, (size_t)MAX_PLAN_BYTES + 1, f);
    if (ferror(f)) {
        note("%s: cannot read the plan", path);
        free(text);
        return NULL;
    }
    if (n > (size_t)MAX_PLAN_BYTES) {
        note("%s: the plan is larger than %ld bytes", path, MAX_PLAN_BYTES);
        free(text);
        return NULL;
    }
    if (memchr(text, '\0', n) != NULL) {
        note("%s: the plan has a NUL byte", path);
        free(text);
        return NULL;
    }
    text[n] = '\0';
    return text;
}

static int hev_main(FILE *plan, FILE *out, const char *plan_path) {
    char *text = read_plan(plan, plan_path), *copy;
    int result;
    fclose(plan);
    if (text == NULL) {
        fclose(out);
        return 2;
    }
    copy = malloc(strlen(text) + 1);
    if (copy == NULL) {
        free(text);
        fclose(out);
        return 2;
    }
    strcpy(copy, text);
    memset(&ctx, 0, sizeof ctx);
    ctx.plan_path = plan_path;
    ctx.pass = 1;
    result = run_plan(copy); /* tokenizing writes into the buffer: pass 2 gets a fresh copy */
    free(copy);
    if (result == 0) {
        memset(&ctx, 0, sizeof ctx);
        ctx.plan_path = plan_path;
        ctx.pass = 2;
        ctx.out = out;
        result = run_plan(text);
        if (!ctx.header_written)
            write_header();
        release_all();
    }
    free(text);
    if (fclose(out) != 0 && result == 0) {
        note("cannot write the output file");
        result = 1;
    }
    return result;
}

#ifdef _WIN32
int wmain(int argc, wchar_t **argv) {
    FILE *plan, *out;
    char path[MAX_LINE];
    _setmode(_fileno(stdout), _O_BINARY);
    _setmode(_fileno(stderr), _O_BINARY);
    if (argc != 3) {
        note("usage: hev_import PLAN OUT.csv");
        return 2;
    }
    if (WideCharToMultiByte(CP_UTF8, 0, argv[1], -1, path, sizeof path, NULL, NULL) == 0)
        strcpy(path, "(plan)");
    plan = _wfopen(argv[1], L"rb");
    if (plan == NULL) {
        note("cannot open the plan %s: %s", path, strerror(errno));
        return 2;
    }
    out = _wfopen(argv[2], L"wb");
    if (out == NULL) {
        note("cannot create the output file: %s", strerror(errno));
        fclose(plan);
        return 2;
    }
    return hev_main(plan, out, path);
}
#else
int main(int argc, char **argv) {
    FILE *plan, *out;
    if (argc != 3) {
        note("usage: hev_import PLAN OUT.csv");
        return 2;
    }
    plan = fopen(argv[1], "rb");
    if (plan == NULL) {
        note("cannot open the plan %s: %s", argv[1], strerror(errno));
        return 2;
    }
    out = fopen(argv[2], "wb");
    if (out == NULL) {
        note("cannot create %s: %s", argv[2], strerror(errno));
        fclose(plan);
        return 2;
    }
    return hev_main(plan, out, argv[1]);
}
#endif

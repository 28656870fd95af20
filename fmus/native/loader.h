/* Stage one of hooptruss-cosim's FMU binary, shared by fmi2.c and fmi3.c: find a Python and
 * the bridge. No Python symbol is referenced here (nm -u shows none): the interpreter already
 * in the process is used when there is one (its version must be the build's), else libpython
 * is dlopen'ed with global symbols: $COSIM_FMU_LIBPYTHON when set, else the build's library
 * recorded in resources/cosim_native.txt, else the sonames recorded there. Then the bridge
 * (resources/<bridge>, compiled against the build's Python.h) is dlopen'ed and starts the
 * interpreter as the build environment's (resources/cosim_native.txt: executable). Nothing
 * is ever unloaded or finalised: a host may load and unload the FMU any number of times. */
#ifndef COSIM_LOADER_H
#define COSIM_LOADER_H
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bridge.h"

#define EXPORT __attribute__((visibility("default")))

typedef void (*ld_log_fn)(void *ctx, int status, const char *category, const char *message);

static const cb_api *BRIDGE = NULL;
static pthread_mutex_t LOAD_LOCK = PTHREAD_MUTEX_INITIALIZER;

typedef struct {
    char module[512], cls[256], executable[4096], libpython[4096], sonames[1024], version[32], bridge[256];
} ld_config;

static void ld_say(ld_log_fn log, void *ctx, const char *fmt, ...) {
    char msg[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (log) log(ctx, CB_ERROR, "logStatusError", msg);
}

/* A file: URI (or a plain path) as a path without a trailing slash; NULL if it is none. */
static char *ld_uri_path(const char *uri) {
    if (!uri || !*uri) return NULL;
    const char *p = uri;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        else if (*p != '/') return NULL; /* another host */
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    }
    char *out = malloc(strlen(p) + 1), *o = out;
    if (!out) return NULL;
    for (; *p; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = 0;
    while (o > out + 1 && o[-1] == '/') *--o = 0;
    return out;
}

/* The resources folder beside this binary's binaries/<platform>/ folder. */
static char *ld_resources_of_binary(void) {
    Dl_info info;
    if (!dladdr((void *)ld_uri_path, &info) || !info.dli_fname) return NULL;
    char *p = strdup(info.dli_fname);
    for (int up = 0; p && up < 3; up++) {
        char *s = strrchr(p, '/');
        if (!s) { free(p); return NULL; }
        *s = 0;
    }
    char *out = p ? malloc(strlen(p) + 16) : NULL;
    if (out) sprintf(out, "%s/resources", p);
    free(p);
    return out;
}

static int ld_read_config(const char *resources, ld_config *c, ld_log_fn log, void *ctx) {
    memset(c, 0, sizeof *c);
    char path[4200];
    snprintf(path, sizeof path, "%s/cosim_native.txt", resources);
    FILE *f = fopen(path, "r");
    if (!f) {
        ld_say(log, ctx, "cannot read %s: the FMU's resources are incomplete", path);
        return 0;
    }
    char line[8192];
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = 0;
        char *eq = strchr(line, '=');
        if (!eq) continue;
        *eq = 0;
        const char *k = line, *v = eq + 1;
#define FIELD(name) if (strcmp(k, #name) == 0) snprintf(c->name, sizeof c->name, "%s", v);
        FIELD(module) FIELD(cls) FIELD(executable) FIELD(libpython) FIELD(sonames) FIELD(version) FIELD(bridge)
#undef FIELD
    }
    fclose(f);
    if (!*c->module || !*c->cls || !*c->bridge || !*c->version) {
        ld_say(log, ctx, "%s lacks module, cls, bridge or version", path);
        return 0;
    }
    return 1;
}

/* Whether Python version string v ("3.11.7 (main, ...") is of version want ("3.11"). */
static int ld_same_version(const char *v, const char *want) {
    size_t n = strlen(want);
    return v && strncmp(v, want, n) == 0 && (v[n] == '.' || v[n] == ' ' || v[n] == 0 || v[n] == '+');
}

static void *ld_open_libpython(const ld_config *c, ld_log_fn log, void *ctx) {
    const char *override = getenv("COSIM_FMU_LIBPYTHON");
    void *h;
    if (override && *override) {
        h = dlopen(override, RTLD_NOW | RTLD_GLOBAL);
        if (!h) ld_say(log, ctx, "COSIM_FMU_LIBPYTHON=%s cannot be loaded: %s (this FMU needs Python %s "
                       "with numpy and scipy)", override, dlerror(), c->version);
        return h;
    }
    char tried[8192] = "";
    if (*c->libpython) {
        h = dlopen(c->libpython, RTLD_NOW | RTLD_GLOBAL);
        if (h) return h;
        snprintf(tried, sizeof tried, "%s (%s)", c->libpython, dlerror());
    }
    char names[1024];
    snprintf(names, sizeof names, "%s", c->sonames);
    for (char *save = NULL, *s = strtok_r(names, " ", &save); s; s = strtok_r(NULL, " ", &save)) {
        h = dlopen(s, RTLD_NOW | RTLD_GLOBAL);
        if (h) return h;
        size_t len = strlen(tried);
        snprintf(tried + len, sizeof tried - len, "%s%s", len ? ", " : "", s);
    }
    ld_say(log, ctx, "no Python %s library found (tried %s); this FMU runs its model in Python %s with numpy "
           "and scipy: install it, or set COSIM_FMU_LIBPYTHON to its libpython", c->version, tried, c->version);
    return NULL;
}

/* The bridge, loaded (and Python started) on first use; NULL after an error logged. */
static const cb_api *ld_bridge(const char *resources, const ld_config *c, ld_log_fn log, void *ctx) {
    pthread_mutex_lock(&LOAD_LOCK);
    const cb_api *api = BRIDGE;
    if (api) { pthread_mutex_unlock(&LOAD_LOCK); return api; }
    int (*is_init)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    const char *(*version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
    if (!(is_init && is_init())) {
        void *lib = ld_open_libpython(c, log, ctx);
        if (!lib) goto out;
        version = (const char *(*)(void))dlsym(lib, "Py_GetVersion");
    }
    if (!version || !ld_same_version(version(), c->version)) {
        ld_say(log, ctx, "this FMU's binary was built for Python %s, but the Python %s is %s", c->version,
               (is_init && is_init()) ? "in this process" : "loaded", version ? version() : "unknown");
        goto out;
    }
    char path[4400];
    snprintf(path, sizeof path, "%s/%s", resources, c->bridge);
    void *b = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!b) { ld_say(log, ctx, "cannot load the FMU's Python bridge %s: %s", path, dlerror()); goto out; }
    const cb_api *(*get)(void) = (const cb_api *(*)(void))dlsym(b, "cosim_bridge_api");
    const cb_api *a = get ? get() : NULL;
    if (!a || a->abi != COSIM_BRIDGE_ABI) { ld_say(log, ctx, "%s is not this binary's bridge", path); goto out; }
    char err[4096] = "";
    if (a->start(c->executable, err, sizeof err) != CB_OK) { ld_say(log, ctx, "%s", err); goto out; }
    BRIDGE = api = a;
out:
    pthread_mutex_unlock(&LOAD_LOCK);
    return api;
}

static char *ld_strdup(const char *s) { return strdup(s ? s : ""); }

#endif

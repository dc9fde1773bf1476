/* The loader an FMU linked with `fuzzyride export --link-python` carries next to its
 * binary (binaries/linux64/libfuzzyride_pyload.so, a needed library of the FMU's).
 *
 * PythonFMU's binary embeds CPython but is not linked with libpython, so a host that is
 * not a Python process cannot load it, and an embedded interpreter takes its standard
 * library from whatever python3 comes first on PATH. When the dynamic loader loads the
 * FMU, this constructor runs first and, unless an interpreter is already running (a
 * Python host, whose own libpython serves the FMU):
 *   1. loads the exporting interpreter's libpython with RTLD_GLOBAL (the FMU's extension
 *      modules, math and the like, resolve their symbols in the global scope);
 *   2. points the interpreter at the exporting Python's home (Py_SetPythonHome, or
 *      PYTHONHOME where that function is gone), unless PYTHONHOME is set already.
 * It cannot log through the FMI logger (no instance exists yet): a libpython that cannot
 * be loaded is reported on stderr, naming the file and what to do.
 *
 * Built at export with: cc -shared -fPIC -O2 -DFR_LIBPYTHON=... -DFR_PYTHON_HOME=...
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

#ifndef FR_LIBPYTHON
#error "FR_LIBPYTHON (the path of libpython) must be defined"
#endif
#ifndef FR_PYTHON_HOME
#error "FR_PYTHON_HOME (sys.base_prefix of the exporting Python) must be defined"
#endif
#ifndef FR_SONAME
#define FR_SONAME ""
#endif

static wchar_t home_w[4096];

static int exists(const char *path) {
    struct stat st;
    return stat(path, &st) == 0;
}

__attribute__((constructor)) static void fuzzyride_pyload(void) {
    int (*is_init)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (is_init != NULL && is_init()) {
        return; /* a Python process: its interpreter runs the FMU */
    }
    void *lib = dlopen(FR_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL);
    if (lib == NULL && FR_SONAME[0] != '\0') {
        lib = dlopen(FR_SONAME, RTLD_NOW | RTLD_GLOBAL);
    }
    if (lib == NULL) {
        fprintf(stderr, "fuzzyride FMU: cannot load %s (%s): the FMU was linked with that "
                "Python; install it, or export the FMU again without --link-python and "
                "start the host with LD_PRELOAD=<your libpython>\n", FR_LIBPYTHON, dlerror());
        return;
    }
    if (getenv("PYTHONHOME") != NULL || !exists(FR_PYTHON_HOME)) {
        return;
    }
    void (*set_home)(const wchar_t *) =
        (void (*)(const wchar_t *))dlsym(lib, "Py_SetPythonHome");
    if (set_home != NULL && mbstowcs(home_w, FR_PYTHON_HOME, 4095) != (size_t)-1) {
        set_home(home_w);
    } else {
        setenv("PYTHONHOME", FR_PYTHON_HOME, 0);
    }
}

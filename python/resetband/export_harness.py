"""The test harness of an exported controller (:func:`harness_code`): ``<name>_test.c`` replays the simulated run's
vectors through ``<name>_step`` and checks ``u`` and the reset instants against the simulator's."""

from __future__ import annotations

from . import __version__
from .export_code import MARKER, TOLERANCE


def harness_code(name: str, precision: str, switches: list[tuple[int, int]]) -> str:
    t = precision
    table = ", ".join(f"{{{k}ul, {code}}}" for k, code in switches) or "{0ul, -1}"
    n_switches = len(switches)
    return f"""/* {name}_test.c: {MARKER} {__version__}; checks {name}.c against the simulator.
 *
 * Reads {name}_vectors.csv (r, y_meas, u, reset of resetband's Loop.simulate), runs {name}_step on r and y_meas
 * (switching laws with {name}_set_law at the simulated samples), prints the largest deviation of u, relative to
 * max |u|, and the cost of one {name}_step in ns; exits 1 above {TOLERANCE[t]:g} relative or where a reset
 * instant differs from the simulator's. Arguments: [vectors.csv [u_out [seconds]]]: u_out receives this build's u,
 * one per line ("-" for none); the timing loop runs for `seconds` (default 0.5).
 *
 *   cc -std=c99 -O2 -ffp-contract=off {name}.c {name}_test.c -o {name}_test && ./{name}_test {name}_vectors.csv
 */
#include "{name}.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define TOLERANCE {TOLERANCE[t]!r}
#define N_SWITCHES {n_switches}

static const struct {{
    unsigned long k;
    int law;
}} SWITCHES[] = {{{table}}};

/* One run from _init over the n samples: u[i] from r[i], y[i], fired[i] whether a reset was carried out (if
 * fired is not NULL); returns the reset count. */
static unsigned long run(const double *r, const double *y, double *u, unsigned char *fired, unsigned long n)
{{
    static {name}_state s; /* off the stack: an adaptive band's history can be large */
    unsigned long i, before;
    int next = 0;
    {name}_init(&s);
    for (i = 0; i < n; ++i) {{
        if (next < N_SWITCHES && SWITCHES[next].k == i) {{
            if ({name}_set_law(&s, SWITCHES[next].law, -1) != 0) {{
                fprintf(stderr, "{name}_set_law refused law %d\\n", SWITCHES[next].law);
                exit(2);
            }}
            ++next;
        }}
        before = {name}_resets(&s);
        u[i] = (double){name}_step(&s, ({t})r[i], ({t})y[i]);
        if (fired != NULL) {{
            fired[i] = {name}_resets(&s) != before;
        }}
    }}
    return {name}_resets(&s);
}}

int main(int argc, char **argv)
{{
    const char *path = argc > 1 ? argv[1] : "{name}_vectors.csv";
    FILE *f = fopen(path, "r");
    char line[512];
    double *r = NULL, *y = NULL, *u_ref = NULL, *u = NULL;
    unsigned char *fired = NULL, *fired_ref = NULL;
    unsigned long n = 0, cap = 0, i, identical = 0, worst = 0, passes = 0, resets = 0, moved = 0;
    double max_dev = 0, peak = 0, rel, seconds, ns, timing = argc > 3 ? atof(argv[3]) : 0.5;
    volatile double sink = 0;
    clock_t t0;
    if (f == NULL) {{
        fprintf(stderr, "cannot open %s\\n", path);
        return 2;
    }}
    while (fgets(line, sizeof line, f) != NULL) {{
        char *p = line, *end;
        double v[4];
        int j;
        if (line[0] == '#' || line[0] == 'r') {{
            continue;
        }}
        for (j = 0; j < 4; ++j) {{
            v[j] = strtod(p, &end);
            if (end == p) {{
                fprintf(stderr, "%s: bad line %lu\\n", path, n + 1);
                return 2;
            }}
            p = end + (*end == ',');
        }}
        if (n == cap) {{
            cap = cap ? 2 * cap : 4096;
            r = realloc(r, cap * sizeof *r);
            y = realloc(y, cap * sizeof *y);
            u_ref = realloc(u_ref, cap * sizeof *u_ref);
            fired_ref = realloc(fired_ref, cap);
            if (r == NULL || y == NULL || u_ref == NULL || fired_ref == NULL) {{
                fprintf(stderr, "out of memory\\n");
                return 2;
            }}
        }}
        r[n] = v[0];
        y[n] = v[1];
        u_ref[n] = v[2];
        fired_ref[n] = v[3] != 0;
        ++n;
    }}
    fclose(f);
    u = malloc(n * sizeof *u);
    fired = malloc(n);
    if (n == 0 || u == NULL || fired == NULL) {{
        fprintf(stderr, "%s: no samples\\n", path);
        return 2;
    }}
    resets = run(r, y, u, fired, n);
    if (argc > 2 && strcmp(argv[2], "-") != 0) {{ /* this build's u, one per line, for a bit-level comparison */
        FILE *out = fopen(argv[2], "w");
        if (out == NULL) {{
            fprintf(stderr, "cannot write %s\\n", argv[2]);
            return 2;
        }}
        for (i = 0; i < n; ++i) {{
            fprintf(out, "%.17g\\n", u[i]);
        }}
        fclose(out);
    }}
    for (i = 0; i < n; ++i) {{
        const double dev = fabs(u[i] - u_ref[i]);
        if (dev > max_dev) {{
            max_dev = dev;
            worst = i;
        }}
        if (fabs(u_ref[i]) > peak) {{
            peak = fabs(u_ref[i]);
        }}
        identical += u[i] == u_ref[i];
        moved += fired[i] != fired_ref[i];
    }}
    rel = peak > 0 ? max_dev / peak : max_dev;
    t0 = clock();
    do {{
        sink += (double)run(r, y, u, NULL, n) + u[n - 1];
        ++passes;
        seconds = (double)(clock() - t0) / CLOCKS_PER_SEC;
    }} while (seconds < timing);
    ns = 1e9 * seconds / ((double)passes * (double)n);
    printf("{name} ({t}): %lu samples; largest deviation of u %.3e = %.3e of max |u| = %.6g (sample %lu); "
           "%lu samples identical; %lu resets, %lu samples with a reset where the simulator has none or the "
           "reverse; %.1f ns per {name}_step\\n",
           n, max_dev, rel, peak, worst, identical, resets, moved, ns);
    if (moved > 0) {{
        printf("note: the reset instants differ from the simulator's: an error sample near the law's threshold "
               "is decided the other way (in single precision: below the resolution of r)\\n");
    }}
    printf("samples=%lu max_deviation=%.17g relative_deviation=%.17g identical=%lu resets=%lu "
           "reset_instants_differ=%lu ns_per_step=%.3f\\n",
           n, max_dev, rel, identical, resets, moved, ns);
    printf("%s: largest relative deviation %.3e (tolerance %g), reset instants %s\\n",
           rel <= TOLERANCE && moved == 0 ? "PASS" : "FAIL", rel, TOLERANCE, moved == 0 ? "equal" : "differ");
    free(r);
    free(y);
    free(u_ref);
    free(u);
    free(fired);
    free(fired_ref);
    (void)sink;
    return rel <= TOLERANCE && moved == 0 ? 0 : 1;
}}
"""

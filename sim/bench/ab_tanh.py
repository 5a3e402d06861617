"""A/B timing of generated ``inverse_dynamics`` and ``forward_dynamics`` in one process.

usage: python -m sim.bench.ab_tanh [--count N] [--rounds R] [--calls C] NAME=FILE.c ...

Each FILE.c is a generated ``<robot>.c`` (its package's ``kg_*.h`` beside it); its two
functions are compiled on their own (a copy beside its own headers, renamed NAME_*),
with the generated code's flags (``-O3 -march=native -ffp-contract=fast``), and linked
into one C harness that times every NAME in turn, R rounds of C calls each, cycling
over N random states (q, q̇, q̈ or τ uniform in [-π, π]; N = 256 stays in cache as
``kanegen bench``'s c-loop, N = 100000 streams as its distinct-state loop). Printed per
function and NAME: min and median ns per call over the rounds, and the ratio to the
first NAME of the mins and the median of the per-round ratios. Under load the min is
the robust figure (interference only adds time); run on a quiet machine for medians.

Example (docs/passivity_and_tanh_timings.md)::

    python -m sim.bench.ab_tanh panda=generated/panda/panda.c \\
        old=/path/to/main/generated/panda_friction/panda_friction.c \\
        new=generated/panda_friction/panda_friction.c
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = ["-O3", "-march=native", "-ffp-contract=fast", "-std=c99"]
FUNCTIONS = ("inverse_dynamics", "forward_dynamics")
HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef void (*f4)(const double *, const double *, const double *, const double *, double *);
%(declarations)s
static const char *names[] = {%(names)s};
static f4 functions[2][%(n)d] = {{%(id)s}, {%(fd)s}};
static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}
static unsigned long long state = 88172645463325252ULL;
static double uniform(void)
{
    state ^= state << 13; state ^= state >> 7; state ^= state << 17;
    return (double)(state >> 11) / 9007199254740992.0;
}
static int ascending(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}
int main(int argc, char **argv)
{
    long count = atol(argv[1]), calls = atol(argv[3]), i, k;
    int rounds = atoi(argv[2]), r, f, v, n = %(n)d;
    double *q = malloc(sizeof(double) * 7 * count), *qd = malloc(sizeof(double) * 7 * count);
    double *u = malloc(sizeof(double) * 7 * count), p[1] = {9.81}, out[7], sink = 0.0;
    double *t = malloc(sizeof(double) * 2 * n * rounds), *ratio = malloc(sizeof(double) * rounds);
    for (i = 0; i < 7 * count; ++i) {
        q[i] = 3.141592653589793 * (2 * uniform() - 1);
        qd[i] = 3.141592653589793 * (2 * uniform() - 1);
        u[i] = 3.141592653589793 * (2 * uniform() - 1);
    }
    for (r = -3; r < rounds; ++r)              /* 3 warm-up rounds */
        for (f = 0; f < 2; ++f)
            for (v = 0; v < n; ++v) {
                double start = now();
                for (i = 0, k = 0; i < calls; ++i) {
                    functions[f][v](q + 7 * k, qd + 7 * k, u + 7 * k, p, out);
                    sink += out[0];
                    if (++k == count)
                        k = 0;
                }
                if (r >= 0)
                    t[(f * n + v) * rounds + r] = (now() - start) / (double)calls;
            }
    for (f = 0; f < 2; ++f)
        for (v = 0; v < n; ++v) {
            double *a = t + (f * n + v) * rounds, *base = t + f * n * rounds;
            double lo = a[0], blo = base[0];
            for (r = 0; r < rounds; ++r) {
                ratio[r] = a[r] / base[r];
                lo = a[r] < lo ? a[r] : lo;
                blo = base[r] < blo ? base[r] : blo;
            }
            qsort(ratio, (size_t)rounds, sizeof(double), ascending);
            {
                double *sorted = malloc(sizeof(double) * rounds);
                for (r = 0; r < rounds; ++r)
                    sorted[r] = a[r];
                qsort(sorted, (size_t)rounds, sizeof(double), ascending);
                printf("%%-17s %%-10s min %%7.1f ns  median %%7.1f ns  min/min %%.3f  "
                       "median ratio %%.3f\n", f ? "forward_dynamics" : "inverse_dynamics",
                       names[v], lo, sorted[rounds / 2], lo / blo, ratio[rounds / 2]);
                free(sorted);
            }
        }
    fprintf(stderr, "sink %%g\n", sink);
    return 0;
}
"""


def extract(source: Path, name: str, folder: Path) -> Path:
    """``source``'s preamble and its two functions, renamed ``name_*``, in ``folder``
    beside copies of the package's ``kg_*.h``."""
    text = source.read_text()
    prefix = source.stem
    preamble = text[:re.search(r"^void ", text, re.M).start()]
    preamble = preamble.replace(f'#include "{prefix}.h"\n', '#include "kg_common.h"\n')
    bodies = []
    for function in FUNCTIONS:
        match = re.search(rf"^void {prefix}_{function}\(.*?^}}\n", text, re.M | re.S)
        bodies.append(match.group(0).replace(f"{prefix}_{function}(", f"{name}_{function}(", 1))
    folder.mkdir()
    for header in source.parent.glob("kg_*.h"):
        shutil.copy(header, folder)
    out = folder / f"{name}.c"
    out.write_text(preamble + "\n".join(bodies))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=401)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("variants", nargs="+", metavar="NAME=FILE.c")
    args = parser.parse_args()
    pairs = [v.split("=", 1) for v in args.variants]
    with tempfile.TemporaryDirectory(prefix="tanh-ab-") as tmp:
        objects = []
        for name, path in pairs:
            source = extract(Path(path), name, Path(tmp) / name)
            objects.append(str(source.with_suffix(".o")))
            subprocess.run(["gcc", *FLAGS, "-c", str(source), "-o", objects[-1]], check=True)
        signature = "(const double *, const double *, const double *, const double *, double *)"
        harness = Path(tmp) / "harness.c"
        harness.write_text(HARNESS % {
            "n": len(pairs),
            "declarations": "\n".join(f"void {name}_{f}{signature};"
                                      for name, _ in pairs for f in FUNCTIONS),
            "names": ", ".join(f'"{name}"' for name, _ in pairs),
            "id": ", ".join(f"{name}_inverse_dynamics" for name, _ in pairs),
            "fd": ", ".join(f"{name}_forward_dynamics" for name, _ in pairs)})
        exe = Path(tmp) / "harness"
        subprocess.run(["gcc", "-O2", "-std=c99", str(harness), *objects, "-o", str(exe), "-lm"],
                       check=True)
        subprocess.run([str(exe), str(args.count), str(args.rounds), str(args.calls)], check=True)


if __name__ == "__main__":
    main()

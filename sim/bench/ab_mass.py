"""Interleaved A/B timing of one generated C function from two generated folders.

usage: python -m sim.bench.ab_mass A_FOLDER B_FOLDER [--function mass_matrix] ROBOT...

e.g. ``python -m sim.bench.ab_mass /work/main/generated generated general7 panda_calibrated
panda``. Each robot's function is cut out of ``A_FOLDER/<robot>/<robot>.c`` and
``B_FOLDER/<robot>/<robot>.c``, each file compiled on its own with the extension's flags
(-O3 -march=native -ffp-contract=fast) as the bench's C loop does, the function renamed
(objcopy), linked into one C loop and timed in turns: 301 rounds of 2000 calls over 1024 random
states in [-3, 3], every variant once per round, so a shared machine's slow phases hit
A and B alike. Prints the median and 10th percentile ns per call, B / A, and the
largest difference of B's outputs to A's.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
from pathlib import Path

FLAGS = ("-O3", "-march=native", "-ffp-contract=fast", "-std=c99", "-fPIC")
LOOP = r"""
typedef void (*fn_t)(const double *, const double *, double *);
static int cmp(const void *a, const void *b)
{ double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
static double now(void)
{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return 1e9 * t.tv_sec + t.tv_nsec; }
#define POOL 1024
#define ROUNDS 301
#define CALLS 2000
static double q[POOL * 16 + 64];
static void run(const char *name, fn_t a, fn_t b, int size)
{
    double out[1024], ref[1024], sink = 0, p[8] = {0, 0, -9.81, 0, 0, 0, 0, 0}, m[2][2], d = 0;
    static double ta[ROUNDS], tb[ROUNDS];
    for (int r = 0; r < ROUNDS; ++r)
        for (int f = 0; f < 2; ++f) {
            fn_t fn = f ? b : a;
            long k = 0;
            double s = now();
            for (long i = 0; i < CALLS; ++i) {
                fn(q + 16 * k, p, out);
                sink += out[1];
                if (++k == POOL) k = 0;
            }
            (f ? tb : ta)[r] = (now() - s) / CALLS;
        }
    qsort(ta, ROUNDS, sizeof(double), cmp);
    qsort(tb, ROUNDS, sizeof(double), cmp);
    m[0][0] = ta[ROUNDS / 2]; m[0][1] = ta[ROUNDS / 10];
    m[1][0] = tb[ROUNDS / 2]; m[1][1] = tb[ROUNDS / 10];
    for (int k = 0; k < 16; ++k) {
        a(q + 16 * k, p, ref); b(q + 16 * k, p, out);
        for (int j = 0; j < size; ++j) d = fmax(d, fabs(ref[j] - out[j]));
    }
    printf("%-18s A %7.1f ns (p10 %7.1f)  B %7.1f ns (p10 %7.1f)  B/A %.3f (p10 %.3f)"
           "  max|B-A| %.1e%s\n", name, m[0][0], m[0][1], m[1][0], m[1][1],
           m[1][0] / m[0][0], m[1][1] / m[0][1], d, sink == 1.2345 ? " " : "");
}
"""


def compile_side(folder: Path, robot: str, function: str, tag: str, out: Path) -> int:
    """``<robot>.c`` of ``folder`` compiled on its own (as the bench's C loop links it),
    its ``<robot>_<function>`` renamed ``<tag>_<robot>`` and every other symbol made
    local; returns the number of pointer arguments."""
    source = folder / robot / f"{robot}.c"
    text = source.read_text()
    name = f"{robot}_{function}"
    start = text.index(f"void {name}(")
    signature = text[start:text.index(")", start)]
    obj = out / f"{tag}_{robot}.o"
    subprocess.run(["cc", *FLAGS, f"-I{folder / robot}", "-c", str(source), "-o", str(obj)],
                   check=True)
    subprocess.run(["objcopy", "--redefine-sym", f"{name}={tag}_{robot}", str(obj)], check=True)
    subprocess.run(["objcopy", f"--keep-global-symbol={tag}_{robot}", str(obj)], check=True)
    return signature.count("*")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    parser.add_argument("robots", nargs="+")
    parser.add_argument("--function", default="mass_matrix")
    args = parser.parse_args()
    parts = ["#define _POSIX_C_SOURCE 199309L", "#include <stdio.h>", "#include <stdlib.h>",
             "#include <time.h>", "#include <math.h>"]
    with tempfile.TemporaryDirectory() as tmp:
        out, runs = Path(tmp), []
        for robot in args.robots:
            text = (args.a / robot / f"{robot}.c").read_text()
            body = text[text.index(f"void {robot}_{args.function}("):]
            size = max(int(k) for k in re.findall(r"out\[(\d+)\] =", body[:body.index("\n}")]))
            for tag, folder in (("A", args.a), ("B", args.b)):
                count = compile_side(folder, robot, args.function, tag, out)
                inputs = ", ".join(["const double *"] * (count - 1) + ["double *"])
                passed = ", ".join([f"x + {8 * k}" for k in range(count - 2)] + ["p", "out"])
                parts.append(f"void {tag}_{robot}({inputs});\nstatic void {tag}_{robot}_("
                             f"const double *x, const double *p, double *out) "
                             f"{{ {tag}_{robot}({passed}); }}")
            runs.append((robot, size + 1))
        parts.append(LOOP)
        calls = "\n".join(f'    run("{r}", A_{r}_, B_{r}_, {s});' for r, s in runs)
        parts.append("int main(void)\n{\n    srand(1);\n    for (int i = 0; i < POOL * 16; ++i)"
                     " q[i] = 6.0 * rand() / (double)RAND_MAX - 3.0;\n"
                     + calls + "\n    return 0;\n}\n")
        src, exe = out / "ab.c", out / "ab"
        src.write_text("\n".join(parts))
        objects = [str(o) for o in sorted(out.glob("*.o"))]
        subprocess.run(["cc", "-O2", "-std=c99", "-w", "-o", str(exe), str(src), *objects,
                        "-lm"], check=True)
        subprocess.run([str(exe)], check=True)


if __name__ == "__main__":
    main()

"""Time a Monte Carlo of paper-heading from Python against the CLI's `montecarlo`.

Both fly the same cases (N seeds from 1 x lqr, l1ac, mrac) on the same number of threads;
each side is timed from the start of the work to its results: the CLI as a whole process
(parse, run, write montecarlo.csv), Python from `Scenario.from_file` to the DataFrames.
The two are run alternately `--repeat` times and the medians compared.

    python crates/xrudder-py/bench_montecarlo.py [--runs 1000] [--repeat 3] [--threads N]

The CLI is target/release/xrudder (built with `cargo build --release -p xrudder-cli`), or
the binary in XRUDDER_CLI.
"""

import argparse
import os
import pathlib
import statistics
import subprocess
import tempfile
import time

import xrudder

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "paper-heading.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--max-overhead", type=float, default=None,
                    help="exit 1 when Python's median is more than this fraction over the CLI's")
    a = ap.parse_args()
    exe = os.environ.get("XRUDDER_CLI", str(ROOT / "target" / "release" / "xrudder"))
    cli_t, py_t = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            subprocess.run(
                [exe, "--quiet", "montecarlo", str(SCENARIO), "--runs", str(a.runs),
                 "--threads", str(a.threads), "--out", tmp],
                check=True, stdout=subprocess.DEVNULL,
            )
            cli_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            scn = xrudder.Scenario.from_file(SCENARIO)
            mc = xrudder.montecarlo(scn, runs=a.runs, threads=a.threads)
            py_t.append(time.perf_counter() - t0)
            assert len(mc.runs) == 3 * a.runs
            cli_csv = pathlib.Path(tmp, "montecarlo.csv").read_text()
            assert mc.runs_csv == cli_csv, "Python's cases differ from the CLI's"
    c, p = statistics.median(cli_t), statistics.median(py_t)
    over = p / c - 1.0
    print(f"montecarlo of {SCENARIO.name}: {a.runs} seeds x 3 controllers = {3 * a.runs} runs, "
          f"{a.threads} threads, median of {a.repeat}")
    print(f"  CLI    : {c:8.3f} s   ({', '.join(f'{t:.3f}' for t in cli_t)})")
    print(f"  Python : {p:8.3f} s   ({', '.join(f'{t:.3f}' for t in py_t)})")
    print(f"  overhead of Python over the CLI: {100 * over:+.1f} %  (same cases, identical montecarlo.csv)")
    if a.max_overhead is not None and over > a.max_overhead:
        raise SystemExit(f"overhead {100 * over:.1f} % is above {100 * a.max_overhead:.0f} %")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Render docs/robustness.md from the campaign directories scripts/robustness.sh fills.

Reads, per campaign file given on the command line, OUT/<name>/summary.json (success counts
per scenario x controller x allocator, and a search's envelope) and OUT/<name>/runs.csv (the
fault levels, failed criteria and reasons of every run), and writes one Markdown page:
success rates per scenario and controller, the envelope of each searched factor, the fin
failures by fault mode x allocator, and what fails and why. Standard library only.

    python3 scripts/robustness.py --out target/robustness --doc docs/robustness.md \
        [--wall-s S] [--threads T] campaigns/a.toml campaigns/envelopes/b.toml ...
"""

import argparse
import csv
import json
import os
import re
import sys
import tomllib
from collections import Counter, defaultdict

CONTROLLERS = ["lqr", "l1ac", "mrac", "pid", "smc"]
# Criteria that mean the run did not fly (its metrics are empty).
NOT_FLOWN = {"invalid-sample", "design-refused", "cannot-run", "diverged"}


def pct(ok, n):
    return "-" if n == 0 else f"{100.0 * ok / n:.0f} %"


def num(x):
    if x is None:
        return "-"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"


def reason_key(text):
    """A failure reason without its paths and numbers, to count like reasons together."""
    t = re.sub(r"\S*/\S*\.toml:?\s*", "", text)
    return re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", t).strip()


def clean_reason(text):
    t = re.sub(r"\S*/\S*\.toml:?\s*", "", text).strip()
    return t if len(t) <= 160 else t[:157] + "..."


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def failed(row):
    return [c for c in row["failed"].split(";") if c]


class Campaign:
    def __init__(self, file, out):
        with open(file, "rb") as f:
            self.spec = tomllib.load(f)
        self.file = file
        self.name = self.spec["name"]
        self.dir = os.path.join(out, self.name)
        with open(os.path.join(self.dir, "summary.json")) as f:
            self.summary = json.load(f)
        self.rows = read_rows(os.path.join(self.dir, "runs.csv"))
        self.search = self.spec.get("search")
        self.scenarios = list(dict.fromkeys(r["scenario"] for r in self.rows))
        self.allocators = list(dict.fromkeys(r["allocator"] for r in self.rows))
        self.controllers = [c for c in CONTROLLERS if any(r["controller"] == c for r in self.rows)]

    def rate_table(self, rows=None, by_alloc=None):
        """Success rate per scenario (x allocator) and controller."""
        rows = self.rows if rows is None else rows
        by_alloc = len(self.allocators) > 1 if by_alloc is None else by_alloc
        cnt = defaultdict(lambda: [0, 0])
        for r in rows:
            key = (r["scenario"], r["allocator"] if by_alloc else "", r["controller"])
            cnt[key][0] += r["success"] == "true"
            cnt[key][1] += 1
        header = ["scenario"] + (["allocator"] if by_alloc else []) + [c.upper() for c in self.controllers]
        out = []
        for s in self.scenarios + ["all"]:
            for a in self.allocators if by_alloc else [""]:
                line = [s] + ([a] if by_alloc else [])
                for c in self.controllers:
                    if s == "all":
                        ok = sum(v[0] for k, v in cnt.items() if k[1] == a and k[2] == c)
                        n = sum(v[1] for k, v in cnt.items() if k[1] == a and k[2] == c)
                    else:
                        ok, n = cnt[(s, a, c)]
                    line.append(pct(ok, n))
                out.append(line)
        return table(header, out)

    def base_values(self, quantity):
        """The base scenarios' values of a scenario quantity, by scenario name."""
        keys = {
            "environment.waves.hs_m": ("environment", "waves", "hs_m"),
            "environment.waves.tp_s": ("environment", "waves", "tp_s"),
            "environment.current.speed_mps": ("environment", "current_speed_mps"),
            "measurement_delay_s": ("measurement_delay_s",),
        }
        out = {}
        for s in self.spec["scenarios"]:
            with open(os.path.join(os.path.dirname(self.file), s), "rb") as f:
                scn = tomllib.load(f)
            v = scn
            for k in keys.get(quantity, ("-",)):
                v = v.get(k, {}) if isinstance(v, dict) else {}
            out[scn["name"]] = float(v) if isinstance(v, (int, float)) else 0.0
        return out

    def marginals(self):
        """For a grid: the success rate per value of each numeric factor, per controller."""
        if self.spec.get("sampling", {}).get("method", "grid") != "grid":
            return ""
        out = []
        for f in self.spec.get("factors", []):
            if "levels" in f or "values" not in f:
                continue
            name = f.get("name") or f.get("quantity") or f.get("group")
            cnt = defaultdict(lambda: [0, 0])
            for r in self.rows:
                key = (float(r[name]), r["controller"])
                cnt[key][0] += r["success"] == "true"
                cnt[key][1] += 1
            rows = [[num(v)] + [pct(*cnt[(v, k)]) for k in self.controllers]
                    for v in sorted({k[0] for k in cnt})]
            out.append(f"Success rate per value of `{name}` ({f.get('perturbation', 'relative')} "
                       f"{f.get('group') or f.get('quantity')}), over everything else:\n")
            out.append(table([name] + [k.upper() for k in self.controllers], rows) + "\n")
        return "\n".join(out).rstrip()

    def why(self, rows=None, top=6):
        """The criteria failed most often, and the commonest reasons of runs that did not fly."""
        rows = self.rows if rows is None else rows
        crit = Counter()
        per_ctrl = defaultdict(Counter)
        reasons = Counter()
        example = {}
        for r in rows:
            for c in failed(r):
                crit[c] += 1
                per_ctrl[c][r["controller"]] += 1
                if c in NOT_FLOWN and r["reason"]:
                    k = (c, reason_key(r["reason"]))
                    reasons[k] += 1
                    example.setdefault(k, r["reason"])
                elif c == "lost_control" and r["first_violation"]:
                    # The envelope event, without its time: "heading error growing".
                    k = (c, re.sub(r"^\S+\s+", "", r["first_violation"]))
                    reasons[k] += 1
                    example.setdefault(k, k[1])
        if not crit:
            return "Every run succeeded."
        n = len(rows)
        lines = []
        for c, k in crit.most_common(top):
            by = ", ".join(f"{x.upper()} {per_ctrl[c][x]}" for x in self.controllers if per_ctrl[c][x])
            lines.append(f"- `{c}`: {k} of {n} runs ({by})")
        for (c, _), k in reasons.most_common(4):
            lines.append(f"  - {k} runs `{c}`: {clean_reason(example[(c, _)])}")
        return "\n".join(lines)


def envelope_section(c):
    """The envelope of a one-factor search: per scenario and controller, the range it succeeds over."""
    s = c.search
    factor = s["factor"]
    fspec = c.spec["factors"][0]
    what = fspec.get("group") or fspec.get("quantity")
    pert = fspec.get("perturbation", "relative")
    # An absolute search is in offsets from each base's value: add the base's value back.
    base = c.base_values(fspec.get("quantity")) if pert == "absolute" else {}
    env = {}
    for e in c.summary["envelope"]:
        e = dict(e)
        off = base.get(e["scenario"], 0.0)
        for k in ("nominal", "low", "high", "low_failed_at", "high_failed_at"):
            if e[k] is not None:
                e[k] += off
        e["offset"] = off
        env[(e["scenario"], e["controller"])] = e
    # A one-sided search (its low end is the nominal) has no lower side to report.
    low_token = s["low"] == (0.0 if pert in ("absolute", "relative") else 1.0)
    cells = {}
    for (scn, ctrl), e in env.items():
        if e["low"] is None or e["high"] is None:
            cells[(scn, ctrl)] = f"fails at {num(e['nominal'])}"
            continue
        # A one-sided search's low end is the nominal itself.
        lo = ("≤ " if e["low_failed_at"] is None and not low_token else "") + num(e["low"])
        hi = ("≥ " if e["high_failed_at"] is None else "") + num(e["high"])
        cells[(scn, ctrl)] = f"{lo} – {hi}"
    rows = [[scn] + [cells.get((scn, k), "-") for k in c.controllers] for scn in c.scenarios]
    # Per controller: the range every base scenario survives (the intersection).
    sentences = []
    for k in c.controllers:
        es = [env[(scn, k)] for scn in c.scenarios if (scn, k) in env]
        bad = [e["scenario"] for e in es if e["low"] is None or e["high"] is None]
        good = [e for e in es if e["low"] is not None and e["high"] is not None]
        if not good:
            sentences.append(f"{k.upper()} fails at the nominal value on every base")
            continue
        lo = max(e["low"] for e in good)
        hi = min(e["high"] for e in good)
        lo_s = num(lo)
        s_ = f"{k.upper()} survives {factor} {lo_s}–{num(hi)}"
        if bad:
            s_ += f" (and fails at the nominal value on {', '.join(bad)})"
        sentences.append(s_)
    # Why the edges fail: the criteria of the runs at the first failing points.
    edge = Counter()
    example = {}
    idx = defaultdict(list)
    for r in c.rows:
        idx[(r["scenario"], r["controller"])].append(r)
    for (scn, ctrl), e in env.items():
        for at in ((None if low_token else e["low_failed_at"]), e["high_failed_at"]):
            if at is None:
                continue
            for r in idx[(scn, ctrl)]:
                if abs(float(r[factor]) + e["offset"] - at) <= 1e-9 * max(1.0, abs(at)):
                    for f in failed(r):
                        edge[f] += 1
                        if f in NOT_FLOWN and r["reason"]:
                            example.setdefault(f, r["reason"])
    offs = sorted(set(base.values()))
    shift = f"; the values shown are the base's {num(offs[0])} + the offset" if len(offs) == 1 and offs[0] else ""
    out = [f"### {factor} ({what}, {pert}; offsets {num(s['low'])} … {num(s['high'])} searched{shift})"
           if pert == "absolute" else
           f"### {factor} ({what}, {pert}; searched {num(s['low'])} … {num(s['high'])}, nominal 1)", "",
           c.spec.get("description", ""), "",
           table(["scenario"] + [k.upper() for k in c.controllers], rows), ""]
    out.append("Over every base scenario (the intersection): " + "; ".join(sentences) + ".")
    if edge:
        why = ", ".join(f"`{f}` {n}" for f, n in edge.most_common(4))
        out.append(f"At the first failing points: {why}.")
        for f, ex in example.items():
            out.append(f"`{f}`: {clean_reason(ex)}.")
    return "\n".join(out)


def fin_section(c):
    """Fin failures by fault mode x allocator (success rate over fins, scenarios, controllers)."""
    by_mode = defaultdict(lambda: [0, 0])
    modes = []
    knowns = []
    for r in c.rows:
        lvl = r.get("fault", "none")
        if lvl == "none":
            mode, known = "healthy", ""
        else:
            m = re.match(r"(.+)-(declared|detected|blind)-fin\d$", lvl)
            mode, known = (m.group(1), m.group(2)) if m else (lvl, "")
        if mode not in modes:
            modes.append(mode)
        if known and known not in knowns:
            knowns.append(known)
        for key in [(mode, known, r["allocator"])]:
            by_mode[key][0] += r["success"] == "true"
            by_mode[key][1] += 1
    cols = [(k, a) for k in knowns for a in c.allocators]
    rows = []
    for m in modes:
        if m == "healthy":
            rows.append([m] + [pct(*by_mode[(m, "", a)]) for (_, a) in cols])
        else:
            rows.append([m] + [pct(*by_mode[(m, k, a)]) for (k, a) in cols])
    header = ["fault"] + [f"{a} ({k})" for (k, a) in cols]
    # The issue-12 cells: failure-aware, declared, under the issue-12 criteria.
    i12 = set()
    for cr in c.spec.get("criteria", []):
        i12.update(cr.get("levels", {}).get("fault", []))
    cell = [r for r in c.rows if r.get("fault") in i12 and r["allocator"] == "failure-aware"]
    ok = sum(r["success"] == "true" for r in cell)
    per = defaultdict(lambda: [0, 0])
    for r in cell:
        per[(r["scenario"], r["controller"])][0] += r["success"] == "true"
        per[(r["scenario"], r["controller"])][1] += 1
    i12rows = [[s] + [pct(*per[(s, k)]) for k in c.controllers] for s in c.scenarios]
    return "\n".join([
        "Success rate per fault mode (every fin, both vehicles' turn and dive, all five "
        "controllers) and allocator; `declared`: the controller is told of the fault when it "
        "happens, `detected`: the fault detector must find it. Outside the issue-12 cells a run "
        "fails only by losing control; in the failure-aware (declared) column the issue-12 modes "
        "also carry issue 12's criteria, so it can read below the detected column.", "",
        table(header, rows), "",
        f"The issue-12 cells (failure-aware, declared, stuck −15/−5/0/+5/+15°, floating, "
        f"effectiveness 0 and 0.5; issue 12's bounds and its paired integrals against the "
        f"pseudo-inverse): {ok} of {len(cell)} runs pass ({pct(ok, len(cell))}). Per scenario and "
        f"controller (the fault grid, campaigns/fault-grid.toml, lists the known failures among "
        f"LQR, L1AC and MRAC's):", "",
        table(["scenario"] + [k.upper() for k in c.controllers], i12rows),
    ])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--doc", required=True)
    ap.add_argument("--wall-s", type=float)
    ap.add_argument("--threads", type=int)
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()
    camps = []
    for f in a.files:
        try:
            camps.append(Campaign(f, a.out))
        except FileNotFoundError as e:
            sys.exit(f"robustness.py: {f}: no results ({e.filename}): run scripts/robustness.sh first")
    # The wall time is kept from the last full run when only rendering.
    wall_file = os.path.join(a.out, "wall_s.txt")
    if a.wall_s is not None:
        with open(wall_file, "w") as f:
            f.write(f"{a.wall_s:.0f} {a.threads or ''}\n")
    wall, threads = None, a.threads
    if os.path.exists(wall_file):
        parts = open(wall_file).read().split()
        wall = float(parts[0])
        threads = int(parts[1]) if len(parts) > 1 else threads
    runs = sum(c.summary["runs"] for c in camps)
    version = ""
    for c in camps:
        try:
            version = json.load(open(os.path.join(c.dir, "manifest.json")))["xrudder"]
            break
        except (OSError, KeyError, ValueError):
            pass
    md = []
    md.append("# Robustness campaigns: results\n")
    md.append(
        "<!-- Generated by scripts/robustness.py from target/robustness/; do not edit by hand. -->\n")
    md.append(
        "Every shipped robustness campaign (campaigns/*.toml but the CI smoke campaign and the "
        "issue-12 fault grid, and the envelope searches campaigns/envelopes/*.toml), flown and "
        "tabled by\n\n    scripts/robustness.sh\n\n"
        f"(a release build, `--threads` all cores). **Not run by CI.** The last full run: "
        f"{runs} runs in {num(wall) if wall is not None else '?'} s wall time on "
        f"{threads or '?'} threads (a 2-core machine), xrudder {version}. The campaign file "
        "format is docs/campaigns.md; sharding a campaign over a cluster is docs/cluster.md. "
        "A run succeeds when it keeps control (stays in its envelope) and passes its campaign's "
        "criteria: here |e_ψ| ≤ 5° and |e_z| ≤ 0.5 m against the shaped reference from `settle_s` "
        "(30 s) after the last command or the fault to the end, as in issue 12's fault grid; a "
        "run that cannot fly (a plant that does not trim, a sea the wave model refuses) counts "
        "as a failure with its reason. Most `cannot-run` failures are REMUS 100 samples without a "
        "level trim, which is physics, not a defect: Prestero's REMUS trims with fin 1 at "
        "about −10.7° of its 13.6° (−5.9° of stern plane against its 7 N of positive buoyancy "
        "and the pitch-unstable M_uw, −4.8° of roll fin against the propeller torque; "
        "vehicles/remus100.toml), so more buoyancy, less fin lift or larger hull moments leave "
        "no trim within the fins (the message then shows the solver's last, out-of-limit "
        "iterate).\n")
    md.append(table(["campaign", "runs", "successes", "rate"],
                    [[f"[{c.name}](#{c.name})", c.summary["runs"], c.summary["successes"],
                      pct(c.summary["successes"], c.summary["runs"])] for c in camps]))
    md.append("")
    grid = [c for c in camps if not c.search]
    env = [c for c in camps if c.search]
    for c in grid:
        md.append(f"## {c.name}\n")
        md.append(f"{c.spec.get('description', '')} ({c.file}).\n")
        if "fault" in (c.rows[0] if c.rows else {}):
            md.append(fin_section(c) + "\n")
            md.append("Per scenario, allocator and controller (all fault levels):\n")
        else:
            md.append("Success rate per scenario and controller:\n")
        md.append(c.rate_table() + "\n")
        marg = c.marginals()
        if marg:
            md.append(marg + "\n")
        md.append("What fails and why (a run may fail several criteria):\n")
        md.append(c.why() + "\n")
    if env:
        md.append("## Envelopes\n")
        md.append(
            "One factor at a time, per base scenario and controller: the range of the factor "
            "over which the run succeeds, found from the nominal outwards by bisection (the "
            "nominal, the end of the range, then 7 halvings: the edge is known to within "
            "1/128 of the searched side). `≥`/`≤`: the end of the searched range still "
            "succeeds; `fails at x`: the base scenario fails at the nominal value x already. The "
            "nominal run is flown once per side, so it appears twice in runs.csv. Bisection assumes one edge per side: a failure inside the range that "
            "heals further out is not seen.\n")
        for c in env:
            md.append(f"<a id=\"{c.name}\"></a>\n")
            md.append(envelope_section(c) + "\n")
    text = "\n".join(md).rstrip() + "\n"
    with open(a.doc, "w") as f:
        f.write(text)


if __name__ == "__main__":
    main()

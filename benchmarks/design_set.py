"""qftedu.design on its benchmark set (qftedu.cases.benchmarks) and on random well-posed problems
(qftedu.cases.random_problems): per problem, the time to design, the high-frequency gain against the
published (or the course's manual) controller's, and the validation's worst excess of ours and of
theirs; for the random problems, the share designed and validated. Each design's K and F are stored
(coefficients), so a test can validate them again.

Usage: python benchmarks/design_set.py [--seeds N] [--only-random] [NAME ...]
(writes benchmarks/design_set.json; --only-random replaces only its random problems' results;
--markdown prints the file's table as chapter 08 shows it)
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _coefficients(G) -> list:
    """[numerator, denominator] of a SISO TransferFunction (highest power first), for the JSON file:
    tests/test_design.py validates the stored designs again."""
    return [[float(v) for v in G.num[0][0]], [float(v) for v in G.den[0][0]]]


def _worst(report) -> float:
    return max(r[1] for r in report.rows)


def measure(names=None, seeds: int = 20) -> dict:
    """{"problems": [...], "random": {...}}: see the module."""
    import qftedu
    from qftedu.analysis import validate
    from qftedu.automatic import high_frequency_gain
    from qftedu.cases.benchmarks import benchmarks
    from qftedu.cases.random_problems import random_problem

    rows = []
    for b in benchmarks(names):
        published = validate(b.problem, b.published)
        t = time.perf_counter()
        try:
            d = qftedu.design(b.problem, relative_degree=b.relative_degree, prefilter=b.prefilter, progress=False)
            ours = dict(k=d.high_frequency_gain, asymptote=high_frequency_gain(d.K)[0], worst_db=_worst(d.report),
                        method=d.method, rounds=d.rounds, prefilter=d.F is not None,
                        K=_coefficients(d.K), F=None if d.F is None else _coefficients(d.F))
        except qftedu.DesignError as err:
            ours = dict(k=None, error=str(err).split("\n")[0])
        k_pub = b.published_high_frequency_gain
        rows.append(dict(name=b.name, seconds=time.perf_counter() - t, published_k=k_pub,
                         published_worst_db=_worst(published), published_validated=published.ok,
                         relative_degree=b.relative_degree, source=b.source,
                         ratio=None if ours["k"] is None else ours["k"] / k_pub, **ours))
        print(f"  {b.name}: {rows[-1]['seconds']:.0f} s", flush=True)
    ok, times, failures = 0, [], []
    for seed in range(seeds):
        rp = random_problem(seed)
        t = time.perf_counter()
        try:
            d = qftedu.design(rp.problem, progress=False)
            ok += bool(d.report.ok)
        except qftedu.DesignError as err:
            failures.append(dict(seed=seed, problem=rp.description, error=str(err).split("\n")[0]))
        times.append(time.perf_counter() - t)
    return {"problems": rows, "random": dict(seeds=seeds, designed=ok, success_pct=100.0 * ok / max(seeds, 1),
                                             mean_s=sum(times) / max(len(times), 1), failures=failures)}


def markdown(result) -> str:
    """The problems' rows as the markdown table of chapter 08 (a test checks the chapter holds exactly
    this table for benchmarks/design_set.json: ``python benchmarks/design_set.py --markdown`` prints it)."""
    lines = ["| problem | time (s) | HF gain, ours | published (or manual) | ratio | worst excess, ours (dB) "
             "| theirs (dB) | chosen |", "|---|---|---|---|---|---|---|---|"]
    for r in result["problems"]:
        if r["k"] is None:
            lines.append(f"| {r['name']} | {r['seconds']:.0f} | none | {r['published_k']:.4g} | — | — "
                         f"| {r['published_worst_db']:+.3f} | {r['error']} |")
        else:
            lines.append(f"| {r['name']} | {r['seconds']:.0f} | {r['k']:.4g} | {r['published_k']:.4g} | {r['ratio']:.2f} "
                         f"| {r['worst_db']:+.3f} | {r['published_worst_db']:+.3f} | {r['method']} |")
    return "\n".join(lines)


def table(result) -> str:
    lines = [f"{'problem':<40s} {'time s':>7s} {'k ours':>11s} {'k published':>12s} {'ratio':>6s} "
             f"{'worst dB':>9s} {'theirs dB':>9s}  method"]
    for r in result["problems"]:
        k = f"{r['k']:11.4g}" if r["k"] is not None else f"{'none':>11s}"
        ratio = f"{r['ratio']:6.3f}" if r["ratio"] is not None else f"{'—':>6s}"
        worst = f"{r['worst_db']:+9.3f}" if r["k"] is not None else f"{'—':>9s}"
        lines.append(f"{r['name']:<40s} {r['seconds']:7.1f} {k} {r['published_k']:12.4g} {ratio} {worst} "
                     f"{r['published_worst_db']:+9.3f}  {r.get('method', r.get('error', ''))}")
    rnd = result["random"]
    lines.append(f"random well-posed problems: {rnd['designed']} of {rnd['seeds']} designed and validated "
                 f"({rnd['success_pct']:.0f} %), {rnd['mean_s']:.1f} s each on average")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    args = sys.argv[1:]
    seeds = 20
    if "--seeds" in args:
        i = args.index("--seeds")
        seeds = int(args[i + 1])
        del args[i:i + 2]
    out = ROOT / "benchmarks" / "design_set.json"
    if "--markdown" in args:
        print(markdown(json.loads(out.read_text())))
        sys.exit()
    if "--only-random" in args:       # the random problems alone, into the file's other results
        args.remove("--only-random")
        result = json.loads(out.read_text()) if out.exists() else {"problems": []}
        result["random"] = measure([], seeds)["random"]
    else:
        result = measure(args or None, seeds)
    print(table(result))
    out.write_text(json.dumps(result, indent=2) + "\n")

#!/usr/bin/env python3
"""The pre-registered statistics of the confirmatory scooping run (docs/results.md,
"Confirmatory run: pre-registration"), from the studies scripts/confirmatory-scoop.sh wrote.

Per cell: final tests with all three balls, of all final tests, with a 95 % percentile
bootstrap interval over trials (the 5 tests of a trial share one policy; 10,000 resamples of
the trials, seeded); the same for the cell's control tests (features of another seed's frame).
C3 against each baseline taught by the same teacher: a two-sided exact permutation test of the
difference in mean per-trial counts (every split of the pooled trials), Holm's adjustment over
the comparisons made, alpha 0.05. The controls: "the agent uses the camera" stands only if the
other-seed control and the blind-trained cell both score below the lower end of the sighted C3
cell's interval.

The second run (--run 2, the balls around the robot): its cells, the same test of C3 against
EV1 and the same camera claim, seeded with its own seed.

Usage: scripts/confirmatory-scoop-stats.py [--run 1|2] DIR   (DIR: the --out of
confirmatory-scoop.sh). Only the standard library; exit status 2 when DIR holds no cell.
"""
import csv
import itertools
import random
import sys
from pathlib import Path

# Per run: its cells (name, condition, teacher), its comparisons, its seed, its sighted C3 cell.
RUNS = {
    1: {
        "cells": [("c3-expert", "C3", "expert"), ("ev1-expert", "EV1", "expert"),
                  ("c3-blind-expert", "C3", "expert"), ("c3-person", "C3", "person"),
                  ("ev1-person", "EV1", "person"), ("c3white-person", "C3-white", "person")],
        "comparisons": [("c3-expert", "ev1-expert"), ("c3-person", "ev1-person"),
                        ("c3-person", "c3white-person")],
        "seed": 58307141,
        "sighted": "c3-expert",
    },
    2: {
        "cells": [("c3-expert", "C3", "expert"), ("ev1-expert", "EV1", "expert"),
                  ("c3-blind-expert", "C3", "expert")],
        "comparisons": [("c3-expert", "ev1-expert")],
        "seed": 61809274,
        "sighted": "c3-expert",
    },
}
RESAMPLES = 10000


def trial_counts(cell_dir, condition, teacher, control):
    """Per finished trial: (final tests with all three balls, final tests)."""
    out = []
    base = cell_dir / f"{condition}_{teacher}"
    for trial in sorted(base.glob("trial_*"), key=lambda p: int(p.name.split("_")[1])):
        if not (trial / "done").exists():
            continue
        with open(trial / "tests.csv", newline="") as f:
            rows = [r for r in csv.DictReader(f) if r["final"] == "1"
                    and r.get("features_zeroed", "0") == ("1" if control else "0")]
        out.append((sum(1 for r in rows if int(r["score"]) == 3), len(rows)))
    return out


def bootstrap(counts, rng):
    """95 % percentile interval of the share of all-three tests, trials resampled."""
    if not counts:
        return (float("nan"), float("nan"))
    shares = []
    for _ in range(RESAMPLES):
        pick = [counts[rng.randrange(len(counts))] for _ in counts]
        total = sum(n for _, n in pick)
        shares.append(sum(k for k, _ in pick) / total if total else 0.0)
    shares.sort()
    return (shares[int(0.025 * RESAMPLES)], shares[int(0.975 * RESAMPLES) - 1])


def permutation_p(a, b):
    """Two-sided exact permutation p of the difference in means of per-trial counts."""
    pooled = a + b
    observed = abs(sum(a) / len(a) - sum(b) / len(b))
    hits = total = 0
    for pick in itertools.combinations(range(len(pooled)), len(a)):
        chosen = set(pick)
        x = [pooled[i] for i in chosen]
        y = [pooled[i] for i in range(len(pooled)) if i not in chosen]
        total += 1
        if abs(sum(x) / len(x) - sum(y) / len(y)) >= observed - 1e-12:
            hits += 1
    return hits / total


def holm(ps):
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    adjusted = [0.0] * len(ps)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        adjusted[i] = running
    return adjusted


def print_table(root, run, rng):
    """The per-cell table; returns each finished cell's per-trial counts."""
    found = {}
    print("| cell | trials | final tests with all three | share | 95 % interval (trials) |"
          " control (other seed): all three | control interval |")
    print("|---|---|---|---|---|---|---|")
    for name, condition, teacher in run["cells"]:
        if not (root / name).is_dir():
            continue
        sighted = trial_counts(root / name, condition, teacher, False)
        control = trial_counts(root / name, condition, teacher, True)
        if not sighted:
            continue
        found[name] = sighted
        k, n = sum(c for c, _ in sighted), sum(t for _, t in sighted)
        lo, hi = bootstrap(sighted, rng)
        ck, cn = sum(c for c, _ in control), sum(t for _, t in control)
        per_trial = " ".join(str(c) for c, _ in sighted)
        # Every cell draws its control's resamples, so each interval's stream stays as it was.
        clo, chi = bootstrap(control, rng) if control else (float("nan"), float("nan"))
        # A cell trained blind has no control tests: its features are zero throughout.
        control_cells = f"{ck} of {cn} | {clo:.2f}-{chi:.2f}" if cn > 0 else "- | -"
        print(f"| {name} | {len(sighted)} | {k} of {n} ({per_trial}) | {k / n:.2f} |"
              f" {lo:.2f}-{hi:.2f} | {control_cells} |")
    return found


def print_comparisons(run, found):
    """The registered tests among the cells found."""
    made = [(a, b) for a, b in run["comparisons"] if a in found and b in found]
    ps = [permutation_p([c for c, _ in found[a]], [c for c, _ in found[b]]) for a, b in made]
    if not made:
        return
    print("\n| comparison (per-trial counts) | mean difference | exact p | Holm p |"
          " at alpha 0.05 |")
    print("|---|---|---|---|---|")
    for (a, b), p, h in zip(made, ps, holm(ps)):
        ma = sum(c for c, _ in found[a]) / len(found[a])
        mb = sum(c for c, _ in found[b]) / len(found[b])
        print(f"| {a} vs {b} | {ma - mb:+.2f} | {p:.4f} | {h:.4f} |"
              f" {'differs' if h < 0.05 else 'no difference shown'} |")


def print_camera_claim(root, run, found):
    name = run["sighted"]
    if name not in found:
        return
    lo, _ = bootstrap(found[name], random.Random(run["seed"]))
    control = trial_counts(root / name, "C3", "expert", True)
    cn = sum(n for _, n in control)
    cshare = sum(c for c, _ in control) / cn if cn > 0 else None
    blind = found.get("c3-blind-expert")
    bshare = (sum(c for c, _ in blind) / sum(n for _, n in blind)) if blind else None

    def share(x):
        return "not measured" if x is None else f"{x:.2f}"
    if cshare is None or bshare is None:
        verdict = "not measured"
    else:
        verdict = "stands" if cshare < lo and bshare < lo else "does not stand"
    print(f"\nuses the camera: other-seed control {share(cshare)}, blind-trained "
          f"{share(bshare)}, sighted C3 interval's lower end {lo:.2f}: {verdict}")


def main(argv):
    args = argv[1:]
    if not args or args[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if args else 2
    number = 1
    if args[0] == "--run":
        if len(args) < 2 or args[1] not in ("1", "2"):
            print("confirmatory-scoop-stats: --run takes 1 or 2", file=sys.stderr)
            return 2
        number, args = int(args[1]), args[2:]
    if len(args) != 1:
        print(__doc__)
        return 2
    run = RUNS[number]
    root = Path(args[0])
    found = print_table(root, run, random.Random(run["seed"]))
    if not found:
        print(f"confirmatory-scoop-stats: no finished cell in {root}", file=sys.stderr)
        return 2
    print_comparisons(run, found)
    print_camera_claim(root, run, found)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

"""Mutated URDFs through ``load_robot``: how many end as a named error, loaded unchanged, loaded
changed (a silently different model) or a raw exception.

Usage::

    python benchmarks/bench_urdf_mutations.py [--count N] [--seed S] [--max-mutations K] [--show]

Each of N files is the 3-DOF arm of ``tests/robot_files.py`` (with joint dynamics) after 1 to K
random mutations (``tests/_mutations.py``): attributes removed, garbage, negated, limits
swapped, numbers respelled (spaces, underscores, Arabic or full-width digits, a Unicode minus,
tabs, newlines, character references, ...), huge and tiny magnitudes, joints retyped (revolute,
continuous, prismatic, fixed, floating, planar), child links made massless. A loaded model is
*unchanged* when it equals (inertias, joint placements, limits, damping, friction, forward
kinematics at three configurations, to 1e-9) the model of the same file with every number
rewritten as Python's ``float`` reads it; otherwise it is *changed*. ``--show`` prints each
mutation list that ends as changed or raw.
"""

from __future__ import annotations

import argparse
import collections
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from _mutations import (  # type: ignore[import-not-found]  # tests/ is on the path above
    OUTCOMES,
    classify,
    mutate_urdf,
    mutation_base,
    random_mutations,
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000, help="mutated files")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-mutations", type=int, default=3, help="mutations per file")
    parser.add_argument("--show", action="store_true", help="print the changed and raw cases")
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    base = mutation_base()
    counts: collections.Counter[str] = collections.Counter()
    for _ in range(args.count):
        mutations = random_mutations(rng, rng.randint(1, args.max_mutations))
        outcome = classify(mutate_urdf(base, mutations))
        counts[outcome] += 1
        if args.show and outcome in ("loaded changed", "raw exception"):
            print(f"{outcome}: {mutations}")
    for outcome in OUTCOMES:
        print(f"{outcome:>17}: {counts[outcome]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

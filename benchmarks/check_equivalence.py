"""Is a change of the controllers' arithmetic a re-baseline that keeps Table 1? The verdict.

    python benchmarks/check_equivalence.py results/eq_piqp results/eq_daqp results/eq_floor

The three stores hold the same campaign (``+preset=paper campaign.n_trials=200`` or more):
the old arithmetic, the new one, and the old one with ``controller.params.perturb=1e-15``
(the noise floor). The criteria (every Table 1 statistic's change inside its paired
layout-bootstrap interval; outcome agreement with the old store no lower than the floor's)
are :mod:`analysis.equivalence`'s; docs/benchmarks.md, "The re-baseline rule", says why.
Prints a Markdown table and the verdict; exits 0 when equivalent, 1 when not.
"""

from __future__ import annotations

import argparse
import sys

from flags import add_resamples

from analysis.equivalence import check_equivalence, equivalence_markdown
from analysis.load import load_dataset


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", help="store of the old arithmetic")
    ap.add_argument("new", help="store of the new arithmetic")
    ap.add_argument("floor", help="store of the old arithmetic with perturb=1e-15")
    ap.add_argument("--level", type=float, default=0.95, help="familywise level")
    add_resamples(ap, 2000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    stores = [load_dataset(p) for p in (args.old, args.new, args.floor)]
    eq = check_equivalence(*stores, level=args.level, n_resamples=args.resamples,
                           seed=args.seed)
    print(equivalence_markdown(eq, ("old", "new", "floor")))
    return 0 if eq.passed else 1


if __name__ == "__main__":
    sys.exit(main())

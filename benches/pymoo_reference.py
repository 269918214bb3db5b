"""pymoo's NSGA-II on the benchmark problems, measured the way `cargo bench --bench optimizer`
measures ours: population 100, 200 generations, reference point (1.1, 1.1); OSY after mapping the
ideal and nadir of its sampled true front (regions AB, BC, CD, DE, EF) to 0 and 1.

    python3 -m venv /tmp/pymoo && /tmp/pymoo/bin/pip install pymoo==0.6.2
    /tmp/pymoo/bin/python benches/pymoo_reference.py 40

Prints, per problem, the median over seeds 1-5 (the issue's bar) and over seeds 1-N, and for OSY
how many runs reach 99 % of the true front's hypervolume.
"""

import sys

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.indicators.hv import HV
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting


def osy_objectives(x):
    f1 = -(25 * (x[0] - 2) ** 2 + (x[1] - 2) ** 2 + (x[2] - 1) ** 2
           + (x[3] - 4) ** 2 + (x[4] - 1) ** 2)
    return [f1, sum(v * v for v in x)]


def osy_true_front(n=1000):
    pts = []
    for i in range(n):
        s = i / (n - 1)
        x1 = 4.056 + (5 - 4.056) * s
        for x in ([5, 1, 1 + 4 * s, 0, 5, 0], [5, 1, 1 + 4 * s, 0, 1, 0],
                  [x1, (x1 - 2) / 3, 1, 0, 1, 0], [0, 2, 1 + 2.732 * s, 0, 1, 0],
                  [s, 2 - s, 1, 0, 1, 0]):
            pts.append(osy_objectives(x))
    front = np.array(pts)
    return front[NonDominatedSorting().do(front, only_non_dominated_front=True)]


def main():
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    hv = HV(ref_point=np.array([1.1, 1.1]))
    osy = osy_true_front()
    lo, hi = osy.min(axis=0), osy.max(axis=0)
    osy_truth = hv((osy - lo) / (hi - lo))
    for name in ["zdt1", "zdt2", "zdt3", "osy"]:
        values = []
        for seed in range(1, seeds + 1):
            res = minimize(get_problem(name), NSGA2(pop_size=100), ("n_gen", 200),
                           seed=seed, verbose=False)
            f = (res.F - lo) / (hi - lo) if name == "osy" else res.F
            values.append(hv(f))
        values = np.array(values)
        line = (f"{name}: median seeds 1-5 {np.median(values[:5]):.4f}, "
                f"seeds 1-{seeds} {np.median(values):.4f}")
        if name == "osy":
            share = values / osy_truth
            line += (f" ({100 * np.median(share[:5]):.1f} % and {100 * np.median(share):.1f} % "
                     f"of true {osy_truth:.4f}); runs >= 99 %: {(share >= 0.99).sum()}/{seeds}")
        print(line, flush=True)


if __name__ == "__main__":
    main()

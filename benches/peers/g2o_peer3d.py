#!/usr/bin/env python3
"""g2o itself (PyPI's g2opy 2.3.0) on the shared 3-D pose graphs, for docs/SOLVER.md's 3-D table:
Gauss-Newton and Levenberg-Marquardt with the Eigen sparse Cholesky, from the file's own vertices (g2o
loads the file itself), the first vertex held fixed. Only the optimize call is timed. It stops when an
iteration gains less than 1e-6 of chi2, at most --max-iterations (100).

    pip install g2opy==2.3.0
    python3 benches/peers/g2o_peer3d.py ../shared/data/posegraph3d/*.g2o [--repeat 3] [--max-iterations 100]
"""
import statistics
import sys
import time

import g2opy as g2o


def optimizer(path, algorithm, max_iterations):
    solver = g2o.BlockSolverX(g2o.LinearSolverEigenX())
    algo = (g2o.OptimizationAlgorithmGaussNewton(solver) if algorithm == "gn"
            else g2o.OptimizationAlgorithmLevenberg(solver))
    opt = g2o.SparseOptimizer()
    opt.set_algorithm(algo)
    if not opt.load(path):
        sys.exit(f"{path}: g2o could not load it")
    opt.vertex(min(opt.vertices())).set_fixed(True)
    stop = g2o.SparseOptimizerTerminateAction()
    stop.set_gain_threshold(1e-6)
    stop.set_max_iterations(max_iterations)
    opt.add_post_iteration_action(stop)
    opt.initialize_optimization()
    return opt


def main():
    args = sys.argv[1:]
    opts = {"--repeat": 3, "--max-iterations": 100}
    for key in list(opts):
        if key in args:
            k = args.index(key)
            opts[key] = int(args[k + 1])
            del args[k:k + 2]
    print("| graph | solver | solve time (s) | iterations | final chi2 |")
    print("|---|---|---|---|---|")
    for path in args:
        name = path.rsplit("/", 1)[-1].removesuffix(".g2o")
        for algorithm, label in (("gn", "g2o GN (Eigen)"), ("lm", "g2o LM (Eigen)")):
            times = []
            for _ in range(opts["--repeat"]):
                opt = optimizer(path, algorithm, opts["--max-iterations"])
                t = time.perf_counter()
                iterations = opt.optimize(opts["--max-iterations"])
                times.append(time.perf_counter() - t)
            opt.compute_active_errors()
            print(f"| {name} | {label} | {statistics.median(times):.4f} | {iterations} | "
                  f"{opt.chi2():.6f} |", flush=True)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""g2o itself (PyPI's g2opy 2.3.0, g2o's own binding) on the shared pose graphs, for docs/SOLVER.md's
peers table: Gauss-Newton and Levenberg-Marquardt with the Eigen sparse Cholesky, the first vertex held
fixed, CSAIL's missing vertices composed from its odometry as rfslam does. Only the optimize call is
timed. It stops when an iteration gains less than 1e-6 of chi2 (g2o's SparseOptimizerTerminateAction,
the analogue of the function tolerance), at most 100 iterations.

    pip install g2opy==2.3.0
    python3 benches/peers/g2o_peer.py ../shared/data/posegraph/*.g2o [--repeat 3]
"""
import math
import statistics
import sys
import time

import numpy as np
import g2opy as g2o


def read(path):
    """Vertices {id: (x, y, th)} and edges [(i, j, (dx, dy, dth), info 3x3)] of a g2o SE(2) file."""
    vertices, edges = {}, []
    with open(path) as f:
        for line in f:
            t = line.split()
            if not t:
                continue
            if t[0] == "VERTEX_SE2":
                vertices[int(t[1])] = tuple(map(float, t[2:5]))
            elif t[0] == "EDGE_SE2":
                i, j = int(t[1]), int(t[2])
                z = tuple(map(float, t[3:6]))
                a, b, c, d, e, g = map(float, t[6:12])
                info = np.array([[a, b, c], [b, d, e], [c, e, g]])
                edges.append((i, j, z, info))
    if not vertices:
        # Compose the odometry chain (edges i -> i + 1) from the origin, as rfslam does for CSAIL.
        pose = {0: (0.0, 0.0, 0.0)}
        for i, j, (dx, dy, dth), _ in sorted(e for e in edges if e[1] == e[0] + 1):
            x, y, th = pose[i]
            pose[j] = (x + math.cos(th) * dx - math.sin(th) * dy,
                       y + math.sin(th) * dx + math.cos(th) * dy, th + dth)
        vertices = pose
    return vertices, edges


def optimizer(vertices, edges, algorithm):
    solver = g2o.BlockSolverX(g2o.LinearSolverEigenX())
    algo = (g2o.OptimizationAlgorithmGaussNewton(solver) if algorithm == "gn"
            else g2o.OptimizationAlgorithmLevenberg(solver))
    opt = g2o.SparseOptimizer()
    opt.set_algorithm(algo)
    first = min(vertices)
    for vid, (x, y, th) in vertices.items():
        v = g2o.VertexSE2()
        v.set_id(vid)
        v.set_estimate(g2o.SE2(x, y, th))
        v.set_fixed(vid == first)
        opt.add_vertex(v)
    for i, j, (dx, dy, dth), info in edges:
        e = g2o.EdgeSE2()
        e.set_vertex(0, opt.vertex(i))
        e.set_vertex(1, opt.vertex(j))
        e.set_measurement(g2o.SE2(dx, dy, dth))
        e.set_information(info)
        opt.add_edge(e)
    stop = g2o.SparseOptimizerTerminateAction()
    stop.set_gain_threshold(1e-6)
    stop.set_max_iterations(100)
    opt.add_post_iteration_action(stop)
    opt.initialize_optimization()
    return opt


def main():
    args = sys.argv[1:]
    repeat = 3
    if "--repeat" in args:
        k = args.index("--repeat")
        repeat = int(args[k + 1])
        del args[k:k + 2]
    print("| graph | solver | solve time (s) | iterations | final chi2 |")
    print("|---|---|---|---|---|")
    for path in args:
        name = path.rsplit("/", 1)[-1].removesuffix(".g2o")
        vertices, edges = read(path)
        for algorithm, label in (("gn", "g2o GN (Eigen)"), ("lm", "g2o LM (Eigen)")):
            times = []
            for _ in range(repeat):
                opt = optimizer(vertices, edges, algorithm)
                t = time.perf_counter()
                iterations = opt.optimize(100)
                times.append(time.perf_counter() - t)
            opt.compute_active_errors()
            print(f"| {name} | {label} | {statistics.median(times):.4f} | {iterations} | "
                  f"{opt.chi2():.6f} |", flush=True)


if __name__ == "__main__":
    main()

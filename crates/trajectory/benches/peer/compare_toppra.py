#!/usr/bin/env python3
"""Traversal time and computation time of kinesight's parameterisations (the SOCP with clarabel
and the reachability analysis of `topp_ra`) against TOPP-RA (toppra on PyPI, seidel solver) on
the same 6-dof Puma 560 path, grid and limits, in one run.

Both solve exactly the same discretised problem: the Rust example writes the grid and the path
coefficients (q_s, and the torque coefficients m, beta, g of tau = m s'' + beta s'^2 + g, from our
inverse dynamics), and TOPP-RA gets them through precomputed linear constraints, with the same
discretisation scheme.

    cargo build --release -p kinesight-trajectory --example topp_peer
    (the binary is looked up under $CARGO_TARGET_DIR, default target/)
    target/peer-traj/bin/python crates/trajectory/benches/peer/compare_toppra.py [interpolation|collocation]
"""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint as constraint

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
BINARY = os.path.join(TARGET, "release", "examples", "topp_peer")
RUNS = 100


class Precomputed(constraint.LinearConstraint):
    """a u + b x + c = v, F v <= g, x in xbound, all given on the grid."""

    def __init__(self, a, b, c, F, g, xbound, scheme):
        super().__init__()
        self.a, self.b, self.c, self.F, self.g, self.xbound = a, b, c, F, g, xbound
        self.identical = F is not None
        self.discretization_type = scheme
        self.dof = a.shape[1] if a is not None else 0

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        if self.a is not None and self.discretization_type == constraint.DiscretizationType.Interpolation:
            # the same conversion toppra's own constraints apply (both ends of each interval)
            return constraint.canlinear_colloc_to_interpolate(
                self.a, self.b, self.c, self.F, self.g, None, None, gridpoints, identical=True)
        return self.a, self.b, self.c, self.F, self.g, None, self.xbound


def load(path):
    with open(path) as f:
        head = f.readline().split()
        n_points, n = int(head[0]), int(head[1])
        torque = np.array([float(x) for x in f.readline().split()])
        velocity = np.array([float(x) for x in f.readline().split()])
        ours = [float(x) for x in f.readline().split()]  # SOCP, reachability
        rows = np.array([[float(x) for x in f.readline().split()] for _ in range(n_points)])
    grid = rows[:, 0]
    qs, m, beta, g = (rows[:, 1 + k * n:1 + (k + 1) * n] for k in range(4))
    return grid, qs, m, beta, g, torque, velocity, ours


def solve(grid, qs, m, beta, g, torque, velocity, scheme):
    n = qs.shape[1]
    F = np.vstack([np.eye(n), -np.eye(n)])
    w = np.concatenate([torque, torque])
    pc_torque = Precomputed(m, beta, g, F, w, None, scheme)
    with np.errstate(divide="ignore"):
        xmax = np.min(velocity ** 2 / np.maximum(qs ** 2, 1e-300), axis=1)
    xbound = np.stack([np.zeros_like(xmax), xmax], axis=1)
    pc_velocity = Precomputed(None, None, None, None, None, xbound, constraint.DiscretizationType.Collocation)
    path = toppra.SplineInterpolator(np.linspace(0, 1, 5), np.zeros((5, n)))
    instance = toppra.algorithm.TOPPRA([pc_torque, pc_velocity], path, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _ = instance.compute_parameterization(0, 0)
    return sd


def main():
    scheme_name = sys.argv[1] if len(sys.argv) > 1 else "interpolation"
    scheme = constraint.DiscretizationType.Interpolation if scheme_name == "interpolation" else constraint.DiscretizationType.Collocation
    if not os.path.exists(BINARY):
        subprocess.run(["cargo", "build", "--release", "-p", "kinesight-trajectory", "--example", "topp_peer"], cwd=ROOT, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        problem = os.path.join(tmp, "problem.txt")
        run = subprocess.run([BINARY, problem, scheme_name], capture_output=True, text=True, check=True)
        print(run.stdout.strip())
        grid, qs, m, beta, g, torque, velocity, ours = load(problem)
    toppra.setup_logging("WARNING")
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        sd = solve(grid, qs, m, beta, g, torque, velocity, scheme)
        times.append((time.perf_counter() - start) * 1e3)
    if sd is None:
        print("toppra failed")
        return
    theirs = float(np.sum(2 * np.diff(grid) / (sd[:-1] + sd[1:])))
    print(f"toppra ({scheme_name}, seidel): T = {theirs:.9f} s; set-up + parameterisation {np.mean(times):.3f} ms (min {np.min(times):.3f}) over {RUNS} runs")
    for name, t in zip(["SOCP", "reachability"], ours):
        print(f"ours ({name}) / toppra traversal time: {t / theirs:.9f} ({100 * (t / theirs - 1):+.7f} %)")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Duration and timing comparison of kinesight's jerk-limited generator with Ruckig (PyPI).

Generates seeded random state-to-state problems (current and target states inside the limits and
not bound to leave them), solves them with ruckig (Community version, the PyPI wheel) and with our
`otg_batch` example on the same problems, and prints the duration ratios and timings.

    python3 -m venv target/peer-traj && target/peer-traj/bin/pip install ruckig toppra
    cargo build --release -p kinesight-trajectory --example otg_batch
    target/peer-traj/bin/python crates/trajectory/benches/peer/compare_ruckig.py [N] [--dof 1,3,6]
"""
import argparse
import os
import random
import subprocess
import sys
import tempfile
import time

from ruckig import InputParameter, OutputParameter, Result, Ruckig, Trajectory

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))
BINARY = os.path.join(ROOT, "target", "release", "examples", "otg_batch")


def safe(v, a, vmax, amax, jmax):
    if abs(v) > vmax or abs(a) > amax:
        return False
    stop = v + a * abs(a) / (2 * jmax)
    return abs(stop) <= vmax


def random_state(rng, vmax, amax, jmax, kind):
    while True:
        p = rng.uniform(-2.0, 2.0)
        if kind == "rest":
            return p, 0.0, 0.0
        v = rng.uniform(-vmax, vmax) * 0.95
        a = 0.0 if kind == "zero-acc" else rng.uniform(-amax, amax) * 0.95
        if safe(v, a, vmax, amax, jmax):
            return p, v, a


def target_ok(v, a, vmax, jmax):
    # reachable without leaving the velocity limits (backwards safety)
    return abs(v - a * abs(a) / (2 * jmax)) <= vmax


def problems(n, dofs, seed):
    rng = random.Random(seed)
    kinds = ["general", "zero-acc", "rest"]
    out = []
    for k in range(n):
        dof = dofs[k % len(dofs)]
        kind = kinds[(k // len(dofs)) % len(kinds)]
        rows = []
        for _ in range(dof):
            vmax, amax, jmax = rng.uniform(0.5, 3.0), rng.uniform(0.5, 5.0), rng.uniform(1.0, 20.0)
            cur = random_state(rng, vmax, amax, jmax, kind)
            while True:
                tgt = random_state(rng, vmax, amax, jmax, "zero-acc" if kind == "general" and rng.random() < 0.5 else kind)
                if target_ok(tgt[1], tgt[2], vmax, jmax):
                    break
            rows.append((*cur, *tgt, vmax, amax, jmax))
        out.append((kind, rows))
    return out


def ruckig_solve(rows):
    dof = len(rows)
    otg = Ruckig(dof, 0.001)
    inp = InputParameter(dof)
    inp.current_position = [r[0] for r in rows]
    inp.current_velocity = [r[1] for r in rows]
    inp.current_acceleration = [r[2] for r in rows]
    inp.target_position = [r[3] for r in rows]
    inp.target_velocity = [r[4] for r in rows]
    inp.target_acceleration = [r[5] for r in rows]
    inp.max_velocity = [r[6] for r in rows]
    inp.max_acceleration = [r[7] for r in rows]
    inp.max_jerk = [r[8] for r in rows]
    out = OutputParameter(dof)
    res = otg.update(inp, out)
    if res not in (Result.Working, Result.Finished):
        return None, None
    return out.trajectory.duration, out.calculation_duration


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("n", nargs="?", type=int, default=3000)
    parser.add_argument("--dof", default="1,3,6")
    parser.add_argument("--seed", type=int, default=8)
    args = parser.parse_args()
    dofs = [int(x) for x in args.dof.split(",")]
    probs = problems(args.n, dofs, args.seed)
    theirs, calc = [], {d: [] for d in dofs}
    t0 = time.perf_counter()
    for kind, rows in probs:
        d, c = ruckig_solve(rows)
        theirs.append(d)
        if c is not None:
            calc[len(rows)].append(c)
    wall = time.perf_counter() - t0
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
        for _, rows in probs:
            f.write(" ".join([str(len(rows))] + [repr(x) for r in rows for x in r]) + "\n")
        path = f.name
    if not os.path.exists(BINARY):
        subprocess.run(["cargo", "build", "--release", "-p", "kinesight-trajectory", "--example", "otg_batch"], cwd=ROOT, check=True)
    run = subprocess.run([BINARY, path], capture_output=True, text=True, check=True)
    ours = run.stdout.splitlines()
    os.unlink(path)
    worse, errors, ratios, theirs_failed, longest = 0, 0, [], 0, (0.0, None)
    by_kind = {}
    for (kind, rows), t, o in zip(probs, theirs, ours):
        if o.startswith("error"):
            errors += 1
            if errors <= 5:
                print("our error:", o, rows, file=sys.stderr)
            continue
        o = float(o)
        if t is None:
            theirs_failed += 1
            continue
        r = o / t if t > 0 else 1.0
        ratios.append(r)
        by_kind.setdefault(kind, []).append(r)
        if r > 1 + 1e-3:
            worse += 1
            if worse <= 5:
                print(f"longer than ruckig: ours {o:.9f} ruckig {t:.9f} {kind} {rows}", file=sys.stderr)
        if abs(r - 1) > longest[0]:
            longest = (abs(r - 1), (o, t, kind))
    ratios.sort()
    n = len(ratios)
    print(f"problems: {len(probs)} ({args.dof} dof), compared: {n}, our errors: {errors}, ruckig failures: {theirs_failed}")
    print(f"duration ratio ours/ruckig: min {ratios[0]:.9f} median {ratios[n // 2]:.9f} max {ratios[-1]:.9f}")
    print(f"largest |ours/ruckig - 1|: {max(abs(r - 1) for r in ratios):.3e}")
    print(f"longer than ruckig by > 0.1 %: {worse}; shorter by > 0.1 %: {sum(1 for r in ratios if r < 1 - 1e-3)}; within 1e-6: {sum(1 for r in ratios if abs(r - 1) < 1e-6)}")
    for kind, rs in sorted(by_kind.items()):
        print(f"  {kind:9s}: {len(rs)} problems, max ratio {max(rs):.9f}, min {min(rs):.9f}")
    for d in dofs:
        c = sorted(calc[d])
        if c:
            print(f"ruckig {d}-dof calculation_duration (its own clock, us): mean {sum(c) / len(c):.2f}, p99.9 {c[int(0.999 * (len(c) - 1))]:.2f}, max {c[-1]:.2f}")
    print(f"ruckig python wall time per problem (incl. binding): {1e6 * wall / len(probs):.1f} us")
    print(run.stderr.strip())


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Derives the polynomials of the jerk-limited generator (crates/trajectory/src/otg/one_dof.rs).

The maximum-displacement profile has the jerk pattern +J, (a_max), -J, (v_max), -J, (a_min), +J.
For each set of active constraints, the terminal velocity fixes one unknown and the terminal
position gives one polynomial equation in the other; printed here are its coefficients (highest
degree first), which one_dof.rs uses. Run with sympy installed:

    target/peer-traj/bin/pip install sympy
    target/peer-traj/bin/python crates/trajectory/scripts/derive_otg_polynomials.py
"""
import sympy as sp

a0, v0, af, vf, J, P, a1, a2, Ah, Al, t1, t5, h, K, T = sp.symbols(
    "a0 v0 af vf J P a1 a2 Ah Al t1 t5 h K T", real=True)


def seg(state, jerk, t):
    p, v, a = state
    return (p + v * t + a * t ** 2 / 2 + jerk * t ** 3 / 6, v + a * t + jerk * t ** 2 / 2, a + jerk * t)


# no constraint active: peaks a1, a2; h = a1 - a2, a1 + a2 = K / h
s = seg(seg(seg((0, v0, a0), J, (a1 - a0) / J), -J, (a1 - a2) / J), J, (af - a2) / J)
print("v increment:", sp.factor(s[1] - v0))
sub = {a1: (h + K / h) / 2, a2: (K / h - h) / 2}
quartic = sp.Poly(sp.expand(sp.simplify((s[0] - P).subs(sub)) * h ** 3), h)
print("NONE, coefficients in h (times h^3; the two lowest vanish):")
for c in quartic.all_coeffs():
    print("  ", sp.factor(c))

# a1 = a_max: quartic in a2
s = seg(seg(seg(seg((0, v0, a0), J, (Ah - a0) / J), 0, t1), -J, (Ah - a2) / J), J, (af - a2) / J)
t1s = sp.solve(sp.Eq(s[1], vf), t1)[0]
print("ACC0: t1 =", sp.simplify(t1s))
for c in sp.Poly(sp.expand((s[0] - P).subs(t1, t1s) * Ah * J ** 2 * 8), a2).all_coeffs():
    print("  ", sp.factor(c))

# a2 = -a_neg: quartic in a1
s = seg(seg(seg(seg((0, v0, a0), J, (a1 - a0) / J), -J, (a1 + Al) / J), 0, t5), J, (af + Al) / J)
t5s = sp.solve(sp.Eq(s[1], vf), t5)[0]
print("ACC1: t5 =", sp.simplify(t5s))
for c in sp.Poly(sp.expand((s[0] - P).subs(t5, t5s) * Al * J ** 2 * 8), a1).all_coeffs():
    print("  ", sp.factor(c))

# both plateaus: quadratic in t1
s = seg(seg(seg(seg(seg((0, v0, a0), J, (Ah - a0) / J), 0, t1), -J, (Ah + Al) / J), 0, t5), J, (af + Al) / J)
t5s = sp.solve(sp.Eq(s[1], vf), t5)[0]
print("ACC0_ACC1: t5 =", sp.simplify(t5s))
for c in sp.Poly(sp.expand((s[0] - P).subs(t5, t5s)), t1).all_coeffs():
    print("  ", sp.factor(c))

# fixed duration T (the farthest motion): the velocity condition
s = seg(seg(seg(seg((0, v0, a0), J, (Ah - a0) / J), 0, T - (2 * Ah - a0 + af - 2 * a2) / J), -J, (Ah - a2) / J), J, (af - a2) / J)
print("fixed T, a1 = a_max, velocity condition in a2:", [sp.factor(c) for c in sp.Poly(sp.expand((s[1] - vf) * J), a2).all_coeffs()])
s = seg(seg(seg(seg((0, v0, a0), J, (a1 - a0) / J), -J, (a1 + Al) / J), 0, T - (2 * a1 - a0 + 2 * Al + af) / J), J, (af + Al) / J)
print("fixed T, a2 = -a_neg, velocity condition in a1:", [sp.factor(c) for c in sp.Poly(sp.expand((s[1] - vf) * J), a1).all_coeffs()])
s = seg(seg(seg(seg(seg((0, v0, a0), J, (Ah - a0) / J), 0, t1), -J, (Ah + Al) / J), 0, t5), J, (af + Al) / J)
sol = sp.solve([sp.Eq(s[1], vf), sp.Eq(t1 + t5 + (Ah - a0) / J + (Ah + Al) / J + (af + Al) / J, T)], [t1, t5])
print("fixed T, both plateaus: t1 =", sp.simplify(sol[t1]), "; t5 =", sp.simplify(sol[t5]))

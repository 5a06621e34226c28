"""Source generator of the unrolled closed-loop right-hand side of ``CompiledDynamics`` (servo.py).

Kept apart from :mod:`smm_dynamics.cmg.servo` because it is code that writes code: the arithmetic
it emits is that of :meth:`LoopDynamics.rhs` (Valk et al. 2018, Eqs. 6-11, 16, 56-58), term by term.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from smm_dynamics.cmg.servo import LoopDynamics

__all__ = ["generate_rhs_source"]


def _r(v: float) -> str:
    """Exact literal of a float (repr round-trips)."""
    return repr(float(v))


def _lin(terms: list[tuple[float, str]]) -> str:
    """Source of ``sum(c * v)`` with the exact-zero constants dropped (``"0.0"`` if none left)."""
    kept = [f"{_r(c)} * {v}" for c, v in terms if c != 0.0]
    return " + ".join(kept) if kept else "0.0"


def generate_rhs_source(dyn: LoopDynamics) -> str:
    """Python source of ``rhs(x, gdc, want_extra=False)`` unrolled for ``dyn``'s cluster and parameters.

    The statements are those of :meth:`LoopDynamics.rhs` in the same order of operations, with
    every constant of ``dyn`` (axes, inertias, gains, external moment) written as an exact float
    literal. Terms whose constant factor is exactly zero are omitted (adding an exact zero changes
    nothing), so the generated function equals the loop to rounding.

    Args:
        dyn: The loop implementation whose constants are folded in.

    Returns:
        Source text defining ``rhs``; it uses ``cos`` and ``sin`` from its namespace.
    """
    n = dyn.n
    Jtf, Jtg, Jth, Jwh = dyn.Jtf, dyn.Jtg, dyn.Jth, dyn.Jwh
    c_hf, c_p, c_m = Jth - Jtf, Jth - Jtf + Jtg, Jth - Jtf - Jtg
    L: list[str] = ["def rhs(x, gdc, want_extra=False):"]
    e = L.append
    e("    r0, r1, r2, w0, w1, w2 = x[0], x[1], x[2], x[3], x[4], x[5]")
    for i in range(n):
        A, B, Gi = dyn.h0[i], dyn.f0[i], dyn.g[i]
        e(f"    gam = x[{6 + i}]; gd{i} = x[{6 + n + i}]; om{i} = x[{6 + 2 * n + i}]")
        e("    c = cos(gam); s = sin(gam)")
        for a in range(3):
            e(f"    h{i}_{a} = {_lin([(A[a], 'c'), (B[a], 's')])}")
            e(f"    f{i}_{a} = {_lin([(B[a], 'c'), (-A[a], 's')])}")
        e(f"    wf{i} = f{i}_0 * w0 + f{i}_1 * w1 + f{i}_2 * w2")
        e(f"    wg = {_lin([(Gi[0], 'w0'), (Gi[1], 'w1'), (Gi[2], 'w2')])}")
        e(f"    wh{i} = h{i}_0 * w0 + h{i}_1 * w1 + h{i}_2 * w2")
        e(f"    jo = {_r(Jwh)} * om{i}")
        e(f"    cf = jo * (gd{i} + wg) + {_r(c_m)} * wh{i} * gd{i}")
        e(f"    cg = -jo * wf{i}")
        e(f"    ch = {_r(c_p)} * wf{i} * gd{i}")
        op = "=" if i == 0 else "+="
        for a in range(3):
            cgt = f" + cg * {_r(Gi[a])}" if Gi[a] != 0.0 else ""
            e(f"    mw{a} {op} cf * f{i}_{a}{cgt} + ch * h{i}_{a}")
        e(f"    mgam{i} = wf{i} * ({_r(c_hf)} * wh{i} + jo)")
        e(f"    mom{i} = -{_r(Jwh)} * wf{i} * gd{i}")
        e(f"    eg{i} = {_r(dyn.kg)} * (gdc[{i}] - gd{i})")
        e(f"    eh{i} = {_r(dyn.kw)} * ({_r(dyn.Oc)} - om{i})")
    pairs = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))

    def ssum(vec: str, a: int, b: int) -> str:
        return " + ".join(f"{vec}{i}_{a} * {vec}{i}_{b}" for i in range(n))

    for k, (a, b) in enumerate(pairs):
        e(f"    ff{a}{b} = {ssum('f', a, b)}")
        e(f"    hh{a}{b} = {ssum('h', a, b)}")
        e(f"    s{a}{b} = {_r(dyn.jbg[k])} + {_r(Jtf)} * ff{a}{b} + {_r(Jth)} * hh{a}{b}")
    for a in range(3):
        sg = _lin([(dyn.g[i][a], f"eg{i}") for i in range(n)])
        sh = " + ".join(f"h{i}_{a} * eh{i}" for i in range(n))
        e(f"    sg{a} = {sg}")
        e(f"    sh{a} = {sh}")
    e("    p0 = s00 * w0 + s01 * w1 + s02 * w2")
    e("    p1 = s01 * w0 + s11 * w1 + s12 * w2")
    e("    p2 = s02 * w0 + s12 * w1 + s22 * w2")
    m0, m1, m2 = (_r(v) for v in dyn.mext)
    e(f"    bw0 = {m0} - mw0 - (w1 * p2 - w2 * p1)")
    e(f"    bw1 = {m1} - mw1 - (w2 * p0 - w0 * p2)")
    e(f"    bw2 = {m2} - mw2 - (w0 * p1 - w1 * p0)")

    def solve(prefix: str, a: tuple[str, ...], b: tuple[str, str, str]) -> None:
        a00, a01, a02, a11, a12, a22 = a
        e(f"    c00 = {a11} * {a22} - {a12} * {a12}")
        e(f"    c01 = {a02} * {a12} - {a01} * {a22}")
        e(f"    c02 = {a01} * {a12} - {a02} * {a11}")
        e(f"    c11 = {a00} * {a22} - {a02} * {a02}")
        e(f"    c12 = {a01} * {a02} - {a00} * {a12}")
        e(f"    c22 = {a00} * {a11} - {a01} * {a01}")
        e(f"    inv = 1.0 / ({a00} * c00 + {a01} * c01 + {a02} * c02)")
        e(f"    {prefix}0 = (c00 * {b[0]} + c01 * {b[1]} + c02 * {b[2]}) * inv")
        e(f"    {prefix}1 = (c01 * {b[0]} + c11 * {b[1]} + c12 * {b[2]}) * inv")
        e(f"    {prefix}2 = (c02 * {b[0]} + c12 * {b[1]} + c22 * {b[2]}) * inv")

    e(f"    q0 = bw0 - {_r(Jtg)} * sg0 - {_r(Jwh)} * sh0")
    e(f"    q1 = bw1 - {_r(Jtg)} * sg1 - {_r(Jwh)} * sh1")
    e(f"    q2 = bw2 - {_r(Jtg)} * sg2 - {_r(Jwh)} * sh2")
    solve("wc", ("s00", "s01", "s02", "s11", "s12", "s22"), ("q0", "q1", "q2"))
    e("    r_0 = bw0; r_1 = bw1; r_2 = bw2")
    for i in range(n):
        gwc = _lin([(dyn.g[i][0], "wc0"), (dyn.g[i][1], "wc1"), (dyn.g[i][2], "wc2")])
        e(f"    mg{i} = {_r(Jtg)} * eg{i} + {_r(Jtg)} * ({gwc}) - mgam{i}")
        hwc = f"h{i}_0 * wc0 + h{i}_1 * wc1 + h{i}_2 * wc2"
        e(f"    mh{i} = {_r(Jwh)} * eh{i} + {_r(Jwh)} * ({hwc}) - mom{i}")
        e(f"    bg{i} = mg{i} + mgam{i}")
        e(f"    bh{i} = mh{i} + mom{i}")
        for a in range(3):
            gb = f"{_r(dyn.g[i][a])} * bg{i} + " if dyn.g[i][a] != 0.0 else ""
            e(f"    r_{a} -= {gb}h{i}_{a} * bh{i}")
    dh = Jth - Jwh
    for k, (a, b) in enumerate(pairs):
        e(f"    t{a}{b} = {_r(dyn.jb[k])} + {_r(Jtf)} * ff{a}{b} + {_r(dh)} * hh{a}{b}")
    solve("wd", ("t00", "t01", "t02", "t11", "t12", "t22"), ("r_0", "r_1", "r_2"))
    e("    rr = r0 * r0 + r1 * r1 + r2 * r2")
    e("    rw = r0 * w0 + r1 * w1 + r2 * w2")
    e("    a = 1.0 - rr")
    for i in range(n):
        gwd = _lin([(dyn.g[i][0], "wd0"), (dyn.g[i][1], "wd1"), (dyn.g[i][2], "wd2")])
        e(f"    gdd{i} = bg{i} / {_r(Jtg)} - ({gwd})")
        e(f"    omd{i} = bh{i} / {_r(Jwh)} - (h{i}_0 * wd0 + h{i}_1 * wd1 + h{i}_2 * wd2)")
    gds = ", ".join(f"gd{i}" for i in range(n))
    gdds = ", ".join(f"gdd{i}" for i in range(n))
    omds = ", ".join(f"omd{i}" for i in range(n))
    e("    dx = [")
    e("        0.25 * (a * w0 + 2.0 * (r1 * w2 - r2 * w1) + 2.0 * r0 * rw),")
    e("        0.25 * (a * w1 + 2.0 * (r2 * w0 - r0 * w2) + 2.0 * r1 * rw),")
    e("        0.25 * (a * w2 + 2.0 * (r0 * w1 - r1 * w0) + 2.0 * r2 * rw),")
    e(f"        wd0, wd1, wd2, {gds}, {gdds}, {omds},")
    e("    ]")
    e("    if not want_extra:")
    e("        return dx, None")
    for a in range(3):
        terms = " + ".join(
            (f"{_r(dyn.g[i][a])} * ({_r(Jtg)} * gdd{i}) + " if dyn.g[i][a] != 0.0 else "")
            + f"h{i}_{a} * ({_r(Jwh)} * omd{i})"
            for i in range(n)
        )
        e(f"    mi{a} = mw{a} + {terms}")
    mgs = ", ".join(f"mg{i}" for i in range(n))
    mhs = ", ".join(f"mh{i}" for i in range(n))
    e(f"    return dx, (mi0, mi1, mi2, [{mgs}], [{mhs}])")
    return "\n".join(L) + "\n"

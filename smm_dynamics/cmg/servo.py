"""Closed-loop right-hand side of the SGCMG satellite: plant and gimbal-rate servo.

The plant is Valk et al. 2018, Eqs. 6-11; the servo is Eqs. 16 and 56-58.

:class:`LoopDynamics` evaluates it with loops over the gimbals on plain Python floats (for n = 4
about 11 us per call, against about 7 us for the unrolled source that a run-time generator used to
produce; the 6 s scenario stays well under 1 s without it). It takes the state ``x`` as a flat
list ``[rho (3), omega (3), gamma (n), gamma_dot (n), Omega (n)]`` and the held command ``gdc``
(n) and returns ``(x_dot, extra)`` where ``extra`` is ``None`` or ``(M_int_x, M_int_y, M_int_z,
[M_g_1..M_g_n], [M_h_1..M_h_n])`` (internal moment on the array in body axes [N m], Eq. 11, and
the gimbal and flywheel motor torques [N m], Eqs. 56-57).

Equation reading (the PDF text of Eq. 6 lost its brackets): ``Phi acc = [M_ext - M_omega - omega x
J_S omega; M_g + M_gamma; M_h + M_Omega]``, consistent with Eq. (11) and with our Newton-Euler
derivation. ``Phi`` is solved exactly via its Schur complement
``J_S - J_Tg G G^T - J_Wh H H^T = J_B + J_Tf F F^T + (J_Th - J_Wh) H H^T`` (3x3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from smm_dynamics.cmg.cluster import Cluster
    from smm_dynamics.cmg.plant import SatelliteParameters

__all__ = ["LoopDynamics"]

RHS = Callable[[list[float], list[float], bool], tuple[list[float], Any]]


def _solve_sym3(
    a00: float, a01: float, a02: float, a11: float, a12: float, a22: float, b0: float, b1: float, b2: float
) -> tuple[float, float, float]:
    """Solve a symmetric 3x3 system by cofactors (plain floats).

    Nine scalar parameters on purpose (the long-parameter-list rule's exception): this runs in
    every right-hand-side evaluation of the servo loop (twice), where packing the entries into two
    tuples adds about 30 % to the call (0.49 vs 0.63 us, thread CPU) and ``np.linalg.solve`` on a
    3x3 array takes about 8 times as long (4.0 us).
    """
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    inv = 1.0 / det
    return (
        (c00 * b0 + c01 * b1 + c02 * b2) * inv,
        (c01 * b0 + c11 * b1 + c12 * b2) * inv,
        (c02 * b0 + c12 * b1 + c22 * b2) * inv,
    )


class LoopDynamics:
    """Reference (loop) implementation of the closed-loop right-hand side.

    Args:
        params: Satellite parameters.
        cluster: The CMG array (axes in body axes).
        external_moment: Constant external moment on the body, body axes [N m], shape ``(3,)``.
    """

    def __init__(self, params: SatelliteParameters, cluster: Cluster, external_moment: np.ndarray) -> None:
        self.n = n = cluster.n
        G = cluster.gimbal_axes
        H0 = cluster.spin_axes0
        F0 = cluster.torque_axes0
        self.g = [tuple(float(v) for v in G[:, i]) for i in range(n)]
        self.h0 = [tuple(float(v) for v in H0[:, i]) for i in range(n)]
        self.f0 = [tuple(float(v) for v in F0[:, i]) for i in range(n)]
        jb = params.body_inertia
        ggt = G @ G.T
        jbg = jb + params.J_Tg * ggt
        self.jb = tuple(float(jb[a, b]) for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
        self.jbg = tuple(float(jbg[a, b]) for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
        self.Jtf = float(params.J_Tf)
        self.Jtg = float(params.J_Tg)
        self.Jth = float(params.J_Th)
        self.Jwh = float(params.J_Wh)
        self.kg = float(params.k_gimbal)
        self.kw = float(params.k_wheel)
        self.Oc = float(params.wheel_speed)
        self.mext = tuple(float(v) for v in external_moment)

    def rhs(self, x: list[float], gdc: list[float], want_extra: bool = False) -> tuple[list[float], Any]:
        """``(x_dot, extra)`` of the closed loop; see the module docstring."""
        n = self.n
        r0, r1, r2, w0, w1, w2 = x[0], x[1], x[2], x[3], x[4], x[5]
        Jtf, Jtg, Jth, Jwh, kg, kw, Oc = self.Jtf, self.Jtg, self.Jth, self.Jwh, self.kg, self.kw, self.Oc
        c_hf = Jth - Jtf
        c_p = c_hf + Jtg
        c_m = c_hf - Jtg
        # Sums over the gimbals.
        ff00 = ff01 = ff02 = ff11 = ff12 = ff22 = 0.0
        hh00 = hh01 = hh02 = hh11 = hh12 = hh22 = 0.0
        mw0 = mw1 = mw2 = 0.0
        sg0 = sg1 = sg2 = 0.0  # sum g_i k_gd (gdc_i - gd_i)
        sh0 = sh1 = sh2 = 0.0  # sum h_i k_W (Oc - Om_i)
        hs: list[tuple[float, float, float]] = []
        eg: list[float] = []
        eh: list[float] = []
        mgam: list[float] = []
        mom: list[float] = []
        for i in range(n):
            gam = x[6 + i]
            gd = x[6 + n + i]
            om = x[6 + 2 * n + i]
            c = math.cos(gam)
            s = math.sin(gam)
            a0, a1, a2 = self.h0[i]
            b0, b1, b2 = self.f0[i]
            g0, g1, g2 = self.g[i]
            h0 = a0 * c + b0 * s
            h1 = a1 * c + b1 * s
            h2 = a2 * c + b2 * s
            f0 = b0 * c - a0 * s
            f1 = b1 * c - a1 * s
            f2 = b2 * c - a2 * s
            hs.append((h0, h1, h2, f0, f1, f2))
            wf = f0 * w0 + f1 * w1 + f2 * w2
            wg = g0 * w0 + g1 * w1 + g2 * w2
            wh = h0 * w0 + h1 * w1 + h2 * w2
            ff00 += f0 * f0
            ff01 += f0 * f1
            ff02 += f0 * f2
            ff11 += f1 * f1
            ff12 += f1 * f2
            ff22 += f2 * f2
            hh00 += h0 * h0
            hh01 += h0 * h1
            hh02 += h0 * h2
            hh11 += h1 * h1
            hh12 += h1 * h2
            hh22 += h2 * h2
            jo = Jwh * om
            # Eq. (8): M_omega = sum_i [ (J_Wh Om (gd + wg) + (Jth-Jtf-Jtg) wh gd) f
            #                           - J_Wh Om wf g + (Jth-Jtf+Jtg) wf gd h ]
            cf = jo * (gd + wg) + c_m * wh * gd
            cgg = -jo * wf
            ch = c_p * wf * gd
            mw0 += cf * f0 + cgg * g0 + ch * h0
            mw1 += cf * f1 + cgg * g1 + ch * h1
            mw2 += cf * f2 + cgg * g2 + ch * h2
            mgam.append(wf * (c_hf * wh + jo))  # Eq. (9)
            mom.append(-Jwh * wf * gd)  # Eq. (10)
            e_g = kg * (gdc[i] - gd)
            e_h = kw * (Oc - om)
            eg.append(e_g)
            eh.append(e_h)
            sg0 += g0 * e_g
            sg1 += g1 * e_g
            sg2 += g2 * e_g
            sh0 += h0 * e_h
            sh1 += h1 * e_h
            sh2 += h2 * e_h
        # J_S = J_B + J_Tg G G^T + J_Tf F F^T + J_Th H H^T
        q = self.jbg
        s00 = q[0] + Jtf * ff00 + Jth * hh00
        s01 = q[1] + Jtf * ff01 + Jth * hh01
        s02 = q[2] + Jtf * ff02 + Jth * hh02
        s11 = q[3] + Jtf * ff11 + Jth * hh11
        s12 = q[4] + Jtf * ff12 + Jth * hh12
        s22 = q[5] + Jtf * ff22 + Jth * hh22
        p0 = s00 * w0 + s01 * w1 + s02 * w2
        p1 = s01 * w0 + s11 * w1 + s12 * w2
        p2 = s02 * w0 + s12 * w1 + s22 * w2
        me0, me1, me2 = self.mext
        bw0 = me0 - mw0 - (w1 * p2 - w2 * p1)
        bw1 = me1 - mw1 - (w2 * p0 - w0 * p2)
        bw2 = me2 - mw2 - (w0 * p1 - w1 * p0)
        # Servo, Eq. (58): omega_dot_c = J_S^-1 (b_w - J_Tg G k(gdc - gd) - J_Wh H k_W (Oc - Om)).
        wc0, wc1, wc2 = _solve_sym3(
            s00, s01, s02, s11, s12, s22,
            bw0 - Jtg * sg0 - Jwh * sh0,
            bw1 - Jtg * sg1 - Jwh * sh1,
            bw2 - Jtg * sg2 - Jwh * sh2,
        )  # fmt: skip
        # Motor torques, Eqs. (56)-(57); then the right-hand sides of the gimbal and wheel rows.
        r_0 = bw0
        r_1 = bw1
        r_2 = bw2
        bg: list[float] = []
        bh: list[float] = []
        mg_list: list[float] = []
        mh_list: list[float] = []
        for i in range(n):
            g0, g1, g2 = self.g[i]
            h0, h1, h2 = hs[i][0], hs[i][1], hs[i][2]
            m_g = Jtg * eg[i] + Jtg * (g0 * wc0 + g1 * wc1 + g2 * wc2) - mgam[i]
            m_h = Jwh * eh[i] + Jwh * (h0 * wc0 + h1 * wc1 + h2 * wc2) - mom[i]
            mg_list.append(m_g)
            mh_list.append(m_h)
            b_g = m_g + mgam[i]
            b_h = m_h + mom[i]
            bg.append(b_g)
            bh.append(b_h)
            r_0 -= g0 * b_g + h0 * b_h
            r_1 -= g1 * b_g + h1 * b_h
            r_2 -= g2 * b_g + h2 * b_h
        # Schur complement of Phi: J_S - J_Tg G G^T - J_Wh H H^T = J_B + J_Tf F F^T + (J_Th - J_Wh) H H^T
        q = self.jb
        dh = Jth - Jwh
        wd0, wd1, wd2 = _solve_sym3(
            q[0] + Jtf * ff00 + dh * hh00,
            q[1] + Jtf * ff01 + dh * hh01,
            q[2] + Jtf * ff02 + dh * hh02,
            q[3] + Jtf * ff11 + dh * hh11,
            q[4] + Jtf * ff12 + dh * hh12,
            q[5] + Jtf * ff22 + dh * hh22,
            r_0, r_1, r_2,
        )  # fmt: skip
        # MRP kinematics: rho_dot = 1/4 [(1 - r.r) w + 2 r x w + 2 r (r.w)]
        rr = r0 * r0 + r1 * r1 + r2 * r2
        rw = r0 * w0 + r1 * w1 + r2 * w2
        a = 1.0 - rr
        dx = [
            0.25 * (a * w0 + 2.0 * (r1 * w2 - r2 * w1) + 2.0 * r0 * rw),
            0.25 * (a * w1 + 2.0 * (r2 * w0 - r0 * w2) + 2.0 * r1 * rw),
            0.25 * (a * w2 + 2.0 * (r0 * w1 - r1 * w0) + 2.0 * r2 * rw),
            wd0,
            wd1,
            wd2,
        ]
        dx.extend(x[6 + n : 6 + 2 * n])
        gdd = [0.0] * n
        omd = [0.0] * n
        for i in range(n):
            g0, g1, g2 = self.g[i]
            h0, h1, h2 = hs[i][0], hs[i][1], hs[i][2]
            gdd[i] = bg[i] / Jtg - (g0 * wd0 + g1 * wd1 + g2 * wd2)
            omd[i] = bh[i] / Jwh - (h0 * wd0 + h1 * wd1 + h2 * wd2)
        dx.extend(gdd)
        dx.extend(omd)
        if not want_extra:
            return dx, None
        # Internal moment, Eq. (11): M_int = M_omega + J_Tg G gamma_ddot + J_Wh H Omega_dot.
        mi0, mi1, mi2 = mw0, mw1, mw2
        for i in range(n):
            g0, g1, g2 = self.g[i]
            h0, h1, h2 = hs[i][0], hs[i][1], hs[i][2]
            a_g = Jtg * gdd[i]
            a_h = Jwh * omd[i]
            mi0 += g0 * a_g + h0 * a_h
            mi1 += g1 * a_g + h1 * a_h
            mi2 += g2 * a_g + h2 * a_h
        return dx, (mi0, mi1, mi2, mg_list, mh_list)

    def disturbance_moment(self, x: list[float]) -> tuple[float, float, float]:
        """``M_d`` of Eq. (14) with the measured wheel momenta, body axes [N m]."""
        n = self.n
        w0, w1, w2 = x[3], x[4], x[5]
        m0 = m1 = m2 = 0.0
        for i in range(n):
            gam = x[6 + i]
            jo = self.Jwh * x[6 + 2 * n + i]
            c = math.cos(gam)
            s = math.sin(gam)
            a0, a1, a2 = self.h0[i]
            b0, b1, b2 = self.f0[i]
            g0, g1, g2 = self.g[i]
            f0 = b0 * c - a0 * s
            f1 = b1 * c - a1 * s
            f2 = b2 * c - a2 * s
            wg = g0 * w0 + g1 * w1 + g2 * w2
            wf = f0 * w0 + f1 * w1 + f2 * w2
            m0 += jo * (f0 * wg - g0 * wf)
            m1 += jo * (f1 * wg - g1 * wf)
            m2 += jo * (f2 * wg - g2 * wf)
        return m0, m1, m2

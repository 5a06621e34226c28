"""The C kernels of the momentum-constrained Jacobians (smm_dynamics/jacobians/_native_gjm.c) against the NumPy path."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pinocchio as pin
import pytest

import smm_dynamics as smm
from smm_dynamics.exceptions import NonFiniteValue, SingularConfiguration
from smm_dynamics.jacobians import _accel, _batch, attitude_controlled_jacobian, base_controlled_jacobian
from smm_dynamics.jacobians import generalized_jacobian as gjm
from smm_dynamics.jacobians._core import attitude_controlled_from, generalized_from
from smm_dynamics.jacobians._frames import kernel_plan, layout, selected_plan
from smm_dynamics.model.resources import erd_robots_dir

try:
    from smm_dynamics.jacobians import _native_gjm as native
except ImportError:  # not built: the C tests skip (but not in CI, see test_extension_is_built_in_ci)
    native = None

needs_c = pytest.mark.skipif(native is None, reason="C extension not built (python setup.py build_ext --inplace)")

#: example-robot-data arms, loaded with the first link as a free-flying base, and their end effectors.
ERD_ARMS = [
    ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    ("panda_description/urdf/panda.urdf", "panda_leftfinger"),
    ("kinova_description/robots/kinova.urdf", "j2s6s200_link_finger_tip_1"),
    ("xarm_description/urdf/xarm7.urdf", None),
    ("z1_description/urdf/z1.urdf", None),
    ("so_arm_description/urdf/so101.urdf", None),
]


def test_extension_is_built_in_ci():
    if os.environ.get("CI", "").lower() != "true":
        pytest.skip("checked in CI only (CI=true): elsewhere the extension is optional")
    from smm_dynamics.jacobians import _native_gjm  # noqa: F401  (an ImportError fails the test)

    _accel.reset()
    assert _accel.kernels() is not None and _accel.backend() == "C"


@pytest.fixture
def use(monkeypatch):
    """``use(True)``: the C kernels (skips if not built); ``use(False)``: SMM_PURE=1, the NumPy path."""

    def switch(c: bool) -> None:
        if c and native is None:
            pytest.skip("C extension not built")
        if c:
            monkeypatch.delenv("SMM_PURE", raising=False)
        else:
            monkeypatch.setenv("SMM_PURE", "1")
        _accel.reset()
        assert (_accel.kernels() is not None) is c

    yield switch
    monkeypatch.delenv("SMM_PURE", raising=False)
    _accel.reset()


@pytest.fixture(scope="module")
def bundled():
    return {name: smm.load(name) for name in smm.models.names()}


@pytest.fixture(scope="module")
def erd_arms():
    root = erd_robots_dir()
    if root is None:
        pytest.skip("example-robot-data not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # URDF deviations the loader reports (not under test here)
        return {rel.split("/")[0]: smm.load(str(root / rel), ee_frame=ee) for rel, ee in ERD_ARMS}


def random_q(robot, rng, n):
    """n random configurations (non-identity base pose, arm in [-2.5, 2.5] within the limits)."""
    lo, hi = robot.joint_limits
    out = []
    for _ in range(n):
        arm = np.clip(rng.uniform(-2.5, 2.5, robot.n_arm), np.maximum(lo, -2.5), np.minimum(hi, 2.5))
        if robot.planar:
            out.append(robot.configuration(rng.normal(size=2), rng.uniform(-np.pi, np.pi), arm))
        else:
            quat = rng.normal(size=4)
            out.append(robot.configuration(rng.normal(size=3), quat / np.linalg.norm(quat), arm))
    return np.stack(out)


def frame_sets(robot):
    """The default end effector, one other frame by name, and both stacked (the multi-task form)."""
    other = robot.model.frames[len(robot.model.frames) // 2].name
    return (None, other, [robot.model.frames[robot.ee_frame_id].name, other])


def all_paths(robot, Q, task, ee_frame):
    """GJM and attitude-controlled Jacobian of a stack, each also per configuration with and without data=."""
    d = robot.create_data()
    out = {}
    for name, fn in (("gjm", gjm), ("att", attitude_controlled_jacobian)):
        batch = fn(robot, Q, task=task, ee_frame=ee_frame)
        singles = np.stack([fn(robot, q, task=task, ee_frame=ee_frame) for q in Q])
        with_data = np.stack([fn(robot, q, task=task, ee_frame=ee_frame, data=d) for q in Q])
        np.testing.assert_array_equal(singles, batch)  # single == batch, bit for bit, on either path
        np.testing.assert_array_equal(with_data, batch)
        out[name] = batch
    return out


def crba_gjm(robot, q, task, ee_frame):
    """Titus 1998, Eq. 122 from the mass matrix: J* = J_m - J_b M_bb^-1 M_bm (plain NumPy, pin.crba)."""
    M = pin.crba(robot.model, robot.create_data(), q)
    nb = robot.n_base_v
    Jb = base_controlled_jacobian(robot, q, task=task, ee_frame=ee_frame)
    return Jb[:, nb:] - Jb[:, :nb] @ np.linalg.solve(M[:nb, :nb], M[:nb, nb:])


def compare(robot, use, seed, n=6):
    """C against the NumPy path to 1e-12 relative, both against the mass-matrix form, every task and frame set."""
    Q = random_q(robot, np.random.default_rng(seed), n)
    cases = [(t, f) for t in ("position", "pose") for f in frame_sets(robot)]
    use(True)
    fast = [all_paths(robot, Q, t, f) for t, f in cases]
    use(False)
    for (t, f), got in zip(cases, fast, strict=True):
        pure = all_paths(robot, Q, t, f)
        scale = np.abs(pure["gjm"]).max()
        np.testing.assert_allclose(got["gjm"], pure["gjm"], rtol=0, atol=1e-12 * scale, err_msg=f"{t} {f}")
        # J_rest - A_rest / m_T: the same division and subtraction per entry on both paths
        np.testing.assert_array_equal(got["att"], pure["att"])
        ref = np.stack([crba_gjm(robot, q, t, f) for q in Q])
        np.testing.assert_allclose(pure["gjm"], ref, rtol=0, atol=1e-10 * scale, err_msg=f"{t} {f}")


@pytest.mark.parametrize("name", smm.models.names())
def test_c_and_pure_paths_agree_on_bundled_robots(bundled, use, name):
    compare(bundled[name], use, 41)


@pytest.mark.parametrize("arm", [rel.split("/")[0] for rel, _ in ERD_ARMS])
def test_c_and_pure_paths_agree_on_example_robot_data_arms(erd_arms, use, arm):
    compare(erd_arms[arm], use, 42, n=4)


@pytest.mark.parametrize("name", ["ur5_on_satellite", "titus_rrp"])
def test_stacked_kernels_on_arrays_cut_to_the_task(bundled, use, name):
    # generalized_from / attitude_controlled_from on a stack (the workspace maps' and task priority's entry)
    robot = bundled[name]
    Q = random_q(robot, np.random.default_rng(43), 7)
    for task, ee in (("position", None), ("pose", None), ("pose", frame_sets(robot)[2])):
        fids, rows, E, _, _ = layout(robot, task, ee)
        A, J6 = _batch.collect_centroidal(robot, Q, fids=fids)
        got = {}
        for c in (True, False):
            use(c)
            got[c] = generalized_from(robot, A, J6[:, rows], E, Q, False)
        np.testing.assert_allclose(got[True], got[False], rtol=0, atol=1e-12 * np.abs(got[False]).max())
        np.testing.assert_array_equal(got[False], gjm(robot, Q, task=task, ee_frame=ee))  # both pure here
        att = {}
        for c in (True, False):
            use(c)
            att[c] = attitude_controlled_from(robot, A, J6[:, rows], E, Q, False)
        np.testing.assert_array_equal(att[True], att[False])
        np.testing.assert_array_equal(att[False], attitude_controlled_jacobian(robot, Q, task=task, ee_frame=ee))


def test_pure_path_is_forced_by_smm_pure(bundled, monkeypatch):
    for value, pure in (("1", True), ("TRUE", True), (" yes ", True), ("on", True), ("0", False), ("", False)):
        monkeypatch.setenv("SMM_PURE", value)
        _accel.reset()
        assert _accel.disabled() is pure
        assert (_accel.kernels() is None) is (pure or native is None)
        assert _accel.backend() == ("NumPy" if pure or native is None else "C")
    monkeypatch.setenv("SMM_PURE", "1")
    _accel.reset()
    robot = bundled["ur5_on_satellite"]
    Q = random_q(robot, np.random.default_rng(44), 3)
    ref = np.stack([crba_gjm(robot, q, "pose", None) for q in Q])
    np.testing.assert_allclose(gjm(robot, Q, task="pose"), ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    monkeypatch.delenv("SMM_PURE")
    _accel.reset()


def test_without_the_extension_the_pure_path_runs(bundled, monkeypatch):
    # a machine without a C compiler: setup.py skips the optional extension, the import fails
    import sys

    monkeypatch.delenv("SMM_PURE", raising=False)
    monkeypatch.setitem(sys.modules, "smm_dynamics.jacobians._native_gjm", None)  # import raises ImportError
    monkeypatch.delattr(smm.jacobians, "_native_gjm", raising=False)  # (from-import reads the attribute first)
    _accel.reset()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # silently: the pure path is a supported configuration
        assert _accel.kernels() is None and _accel.backend() == "NumPy"
    robot = bundled["titus_rrr"]
    Q = random_q(robot, np.random.default_rng(50), 3)
    ref = np.stack([crba_gjm(robot, q, "pose", None) for q in Q])
    np.testing.assert_allclose(gjm(robot, Q, task="pose"), ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    monkeypatch.undo()
    _accel.reset()


# --------------------------------------------------------------------------- declined configurations


def _scaled(A, planar, s):
    """``A`` with its angular-momentum rows times ``s``: W = A_ww^-1 A_wm and so J* are unchanged.

    Planar: row ``L_z`` is the last (row 5 of Pinocchio's six, row 2 once cut to ``x, y, wz``).
    """
    B = A.copy()
    B[..., (-1,) if planar else (3, 4, 5), :] *= s
    return B


@pytest.mark.parametrize("name", ["ur5_on_satellite", "titus_rr"])
@pytest.mark.parametrize("s", [1e100, 1e-100, 1e-170])
def test_declined_scales_give_the_pure_result(bundled, use, monkeypatch, name, s):
    # |products| overflow (1e100) or underflow (1e-100, 1e-170) in the kernel's test, so it declines;
    # the NumPy path's scaled inverse answers, single and stacked, equal to the unscaled GJM
    robot = bundled[name]
    Q = random_q(robot, np.random.default_rng(45), 4)
    use(False)
    ref = gjm(robot, Q, task="pose")
    ccm = _batch._CCM
    for c in (True, False):
        use(c)
        monkeypatch.setattr(_batch, "_CCM", lambda *a: _scaled(ccm(*a), robot.planar, s))
        single = np.stack([gjm(robot, q, task="pose") for q in Q])
        monkeypatch.setattr(_batch, "_CCM", ccm)
        np.testing.assert_allclose(single, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        fids, rows, E, _, _ = layout(robot, "pose", None)
        A, J6 = _batch.collect_centroidal(robot, Q, fids=fids)
        A = _scaled(A, robot.planar, s)
        got = generalized_from(robot, A, J6[:, rows], E, Q, False)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        if c:  # the kernel itself declined
            out = np.empty((4, *ref.shape[1:]))
            meta = selected_plan(robot, E, len(E))
            assert native.gjm_stack(np.ascontiguousarray(A), np.ascontiguousarray(J6[:, rows]), meta, out) == 0


@pytest.mark.parametrize("c", [True, False], ids=["C", "numpy"])
def test_singular_locked_inertia_is_named_on_either_path(bundled, use, monkeypatch, c):
    robot = bundled["ur5_on_satellite"]
    use(c)
    Q = random_q(robot, np.random.default_rng(46), 5)
    ccm = _batch._CCM

    def singular(model, data, q):
        A = ccm(model, data, q)
        A[3:, 3:6] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]  # rank 2
        return A

    monkeypatch.setattr(_batch, "_CCM", singular)
    with pytest.raises(SingularConfiguration) as info:
        gjm(robot, Q[1])
    np.testing.assert_array_equal(info.value.q, Q[1])
    monkeypatch.setattr(_batch, "_CCM", ccm)
    A, J6 = _batch.collect_centroidal(robot, Q)
    A[2, 3:, 3:6] = 0.0
    with pytest.raises(SingularConfiguration) as info:
        generalized_from(robot, A, J6[:, :3], None, Q, False)
    np.testing.assert_array_equal(info.value.q, Q[2])
    assert info.value.sigma_min == 0.0
    A[2, 3:, 3:6] = np.nan
    with pytest.raises(NonFiniteValue):
        generalized_from(robot, A, J6[:, :3], None, Q, False)


@pytest.mark.parametrize("task", ["position", "pose"])
def test_declined_configuration_of_a_batch_goes_to_the_numpy_path(bundled, use, monkeypatch, task):
    # configurations 3 and CHUNK + 2 decline (angular rows of A times 1e100): the NumPy path answers them
    robot = bundled["titus_rrp"]
    Q = random_q(robot, np.random.default_rng(47), _batch.CHUNK + 5)
    use(False)
    ref = gjm(robot, Q, task=task)
    ccm = _batch._CCM
    bad = {Q[3].tobytes(), Q[_batch.CHUNK + 2].tobytes()}

    def scaled_there(model, data, q):
        A = ccm(model, data, q)
        return _scaled(A, robot.planar, 1e100) if q.tobytes() in bad else A

    for c in (True, False):
        use(c)
        monkeypatch.setattr(_batch, "_CCM", scaled_there)
        got = gjm(robot, Q, task=task)
        one = gjm(robot, Q[3], task=task)
        monkeypatch.setattr(_batch, "_CCM", ccm)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        np.testing.assert_allclose(one, ref[3], rtol=0, atol=1e-12 * np.abs(ref).max())
        if c:  # the batch hands a declined configuration to the single call's NumPy path: bit for bit
            np.testing.assert_array_equal(got[3], one)
            np.testing.assert_array_equal(got[4:], gjm(robot, Q[4:], task=task))  # the others: the kernel's


# --------------------------------------------------------------------------- the extension's own checks


@needs_c
def test_kernel_refuses_bad_arrays_and_plans(bundled):
    robot = bundled["ur5_on_satellite"]
    d = robot.create_data()
    q = random_q(robot, np.random.default_rng(48), 1)[0]
    A = pin.computeCentroidalMap(robot.model, d, q)
    J = pin.getFrameJacobian(robot.model, d, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    meta = kernel_plan(robot, "position", 1)
    out = np.empty((3, robot.n_arm))
    assert native.gjm(A, J, meta, out) is True
    np.testing.assert_allclose(out, crba_gjm(robot, q, "position", None), atol=1e-10)
    bad_args = [
        (A.astype(np.float32), J, meta, out),  # format
        (np.asfortranarray(A), J, meta, out),  # not C-contiguous
        (A, J[:, ::2], meta, out),  # a strided view
        (A, J, meta, np.empty((3, 5))),  # out shape
        (A, J, meta, np.empty((4, robot.n_arm))),
        (A[:, :5], J[:, :5], meta, np.empty((3, 0))),  # fewer columns than the base
        (A, J, meta[:-1], out),  # plan length
        (A, J, np.array([-1.0, *meta[1:]]), out),  # total mass
        (A, J, np.array([*meta[:2], 4.0, *meta[3:]]), out),  # angular rows outside A
        (A, J, np.array([*meta[:3], 6.0, *meta[4:]]), out),  # task row outside J
        (A, J, np.array([*meta[:3], 0.5, *meta[4:]]), out),  # not an index
        (A, J, np.array([*meta[:6], 6.0, *meta[7:]]), out),  # linear row outside A
        (A, J, meta, out[None]),  # ndim
        ([[1.0]], J, meta, out),  # not a buffer of floats
        (A, J, meta, np.empty((3, robot.n_arm)).view(np.int64)),
    ]
    for args in bad_args:
        with pytest.raises(ValueError, match="_native_gjm"):
            native.gjm(*args)
    ro = np.empty((3, robot.n_arm))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="writable"):
        native.gjm(A, J, meta, ro)
    with pytest.raises(TypeError, match="4 or 5 arguments"):
        native.gjm(A, J, meta)
    with pytest.raises(TypeError, match="4 arguments"):
        native.gjm_stack(A[None], J[None], meta)
    stack = np.zeros((3, 3, robot.n_arm))
    assert native.gjm(A, J, meta, stack, 1) is True  # the index form writes out[i] only
    np.testing.assert_array_equal(stack[1], out)
    assert not stack[0].any() and not stack[2].any()
    for i in (-1, 3):
        with pytest.raises(ValueError, match="index"):
            native.gjm(A, J, meta, stack, i)
    with pytest.raises(TypeError):
        native.gjm(A, J, meta, stack, 1.0)
    with pytest.raises(ValueError, match="3-D"):
        native.gjm(A, J, meta, out, 0)
    with pytest.raises(ValueError, match="stacks"):
        native.gjm_stack(np.stack([A, A]), J[None], meta, np.empty((2, 3, robot.n_arm)))
    assert native.gjm_stack(np.empty((0, 6, robot.nv)), np.empty((0, 6, robot.nv)), meta, np.empty((0, 3, 6))) == -1
    assert native.attitude_stack(A[None], J[None], meta, np.empty((1, 3, robot.nv - 3))) == -1


@needs_c
def test_kernel_declines_nan_and_matches_the_closed_form(bundled):
    robot = bundled["titus_elbow"]
    d = robot.create_data()
    q = random_q(robot, np.random.default_rng(49), 1)[0]
    A = pin.computeCentroidalMap(robot.model, d, q)
    J = pin.getFrameJacobian(robot.model, d, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    meta = kernel_plan(robot, "pose", 1)
    out = np.empty((6, robot.n_arm))
    assert native.gjm(A, J, meta, out)
    # Titus 1998, Eqs. 115, 120-121 written out with np.linalg.solve
    W = np.linalg.solve(A[3:, 3:6], A[3:, 6:])
    L = np.vstack([A[:3, 3:] / robot.total_mass, np.zeros((3, robot.nv - 3))])
    np.testing.assert_allclose(out, J[:, 6:] - (J[:, 3:6] - L[:, :3]) @ W - L[:, 3:], rtol=0, atol=1e-12)
    A[4, 4] = np.nan
    assert native.gjm(A, J, meta, out) is False

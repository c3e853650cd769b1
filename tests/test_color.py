"""calib.color against colour-science 0.4 (independent truth) and Sharma et al. (2005)."""

import jax

jax.config.update("jax_enable_x64", True)

import colour  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from calib.problem import color as C  # noqa: E402

# Tests jit everything with cheap XLA CPU compiles (2-3x faster to compile; eager op-by-op
# compiles are slower still). test_eager_equals_jit covers eager and default-jit use.
FAST = {"xla_backend_optimization_level": 0, "xla_llvm_disable_expensive_passes": True}


def jit(f):
    return jax.jit(f, compiler_options=FAST)


J = type("J", (), {n: staticmethod(jit(getattr(C, n))) for n in
                   ("srgb_to_linear", "linear_to_srgb", "srgb_to_xyz", "xyz_to_lab", "srgb_to_lab",
                    "delta_e_2000", "delta_e_2000_srgb")})

RNG = np.random.default_rng(20240611)
SRGB = np.concatenate([RNG.uniform(0.0, 1.0, (600, 3)),
                       [[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5], [0.04, 0.0405, 0.0404],
                        [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.003, 0.2, 0.9]]])
SRGB2 = RNG.uniform(0.0, 1.0, SRGB.shape)
# Tolerances: float64 vs colour-science's float64; float32 vs the float64 truth.
TOL = {np.float64: dict(rtol=1e-9, atol=1e-12), np.float32: dict(rtol=2e-5, atol=2e-6)}
LAB_ATOL32 = 2e-4  # L*a*b* units (~100 * float32 eps * a few)


def random_lab(n, rng):
    lab = np.stack([rng.uniform(0, 100, n), rng.uniform(-128, 128, n), rng.uniform(-128, 128, n)], -1)
    lab[: n // 10, 1:] = 0.0                                  # exact neutrals: h = atan2(0, 0)
    lab[n // 10: n // 5, 1] = 0.0                             # a = 0 only
    lab[n // 5: n // 4, 1:] = rng.normal(0, 1e-3, (n // 4 - n // 5, 2))  # near-neutral
    return lab


LAB1 = random_lab(800, RNG)
LAB2 = random_lab(800, RNG)[RNG.permutation(800)]
LAB2[:40] = LAB1[:40]  # identical pairs (ΔE = 0), incl. identical neutrals


def ref_lab(srgb):
    return colour.XYZ_to_Lab(colour.sRGB_to_XYZ(srgb))


# ----------------------------------------------------------------------------------- values


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_eotf_and_inverse_match_colour(dt):
    v = np.concatenate([SRGB.ravel(), np.linspace(-0.05, 1.2, 101)])
    lin = J.srgb_to_linear(v.astype(dt))
    np.testing.assert_allclose(lin, colour.models.eotf_sRGB(v), **TOL[dt])
    l = np.concatenate([colour.models.eotf_sRGB(SRGB.ravel()), np.linspace(-0.01, 1.5, 101)])
    np.testing.assert_allclose(J.linear_to_srgb(l.astype(dt)),
                               colour.models.eotf_inverse_sRGB(l), **TOL[dt])
    np.testing.assert_allclose(J.linear_to_srgb(J.srgb_to_linear(v.astype(dt))), v, **TOL[dt])


def test_eotf_knee_follows_iec_threshold():
    # IEC 61966-2-1: linear segment for V <= 0.04045 (colour-science switches at 0.040449936,
    # the two pieces differ by 7e-7 relative in between).
    assert float(J.srgb_to_linear(0.04045)) == pytest.approx(0.04045 / 12.92, rel=1e-15)
    assert float(J.linear_to_srgb(0.0031308)) == pytest.approx(0.0031308 * 12.92, rel=1e-15)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_srgb_to_xyz_matches_colour(dt):
    got = J.srgb_to_xyz(SRGB.astype(dt))
    np.testing.assert_allclose(got, colour.sRGB_to_XYZ(SRGB), **TOL[dt])
    ref = colour.sRGB_to_XYZ(SRGB, illuminant=C.CCS_D65, apply_cctf_decoding=True)
    np.testing.assert_allclose(got, ref, **TOL[dt])
    # Linear input: the matrix alone.
    lin = np.asarray(J.srgb_to_linear(SRGB))
    np.testing.assert_allclose(J.srgb_to_xyz(SRGB), colour.sRGB_to_XYZ(lin, apply_cctf_decoding=False),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(J.srgb_to_xyz(np.ones(3)), [0.9505, 1.0, 1.089], rtol=1e-12)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_xyz_to_lab_matches_colour(dt):
    xyz = np.concatenate([colour.sRGB_to_XYZ(SRGB), RNG.uniform(0, 0.01, (100, 3)),  # knee region
                          [[216 / 24389, 216 / 24389, 216 / 24389]]])
    atol = 1e-10 if dt == np.float64 else LAB_ATOL32
    np.testing.assert_allclose(J.xyz_to_lab(xyz.astype(dt)), colour.XYZ_to_Lab(xyz), rtol=0, atol=atol)
    d50 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D50"]
    np.testing.assert_allclose(J.xyz_to_lab(xyz.astype(dt), white=colour.xy_to_XYZ(d50)),
                               colour.XYZ_to_Lab(xyz, illuminant=d50), rtol=0, atol=atol)
    np.testing.assert_allclose(C.D65, colour.xy_to_XYZ(C.CCS_D65), rtol=1e-15)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_srgb_to_lab_matches_colour(dt):
    atol = 1e-10 if dt == np.float64 else LAB_ATOL32
    np.testing.assert_allclose(J.srgb_to_lab(SRGB.astype(dt)), ref_lab(SRGB), rtol=0, atol=atol)
    np.testing.assert_allclose(J.srgb_to_lab(np.zeros(3)), [0, 0, 0], atol=1e-12)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_delta_e_2000_matches_colour(dt):
    ref = colour.delta_E(LAB1, LAB2, method="CIE 2000")
    got = J.delta_e_2000(LAB1.astype(dt), LAB2.astype(dt))
    atol = 1e-10 if dt == np.float64 else 5e-4
    np.testing.assert_allclose(got, ref, rtol=0, atol=atol)
    assert np.all(np.asarray(got)[:40] == 0)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_delta_e_2000_srgb_matches_colour(dt):
    ref = colour.delta_E(ref_lab(SRGB), ref_lab(SRGB2), method="CIE 2000")
    got = J.delta_e_2000_srgb(SRGB.astype(dt), SRGB2.astype(dt))
    atol = 1e-10 if dt == np.float64 else 5e-4
    np.testing.assert_allclose(got, ref, rtol=0, atol=atol)


# No subnormals: XLA flushes them to zero. Ties |h1' - h2'| = 180 are skipped: the mean hue
# switches branch there (CIEDE2000 jumps, by up to ~3 ΔE) and a 1-ulp difference between XLA's
# and libm's atan2 (or a flushed b -> 0, h' = 0 vs 360) picks the other branch.
_f = dict(allow_subnormal=False)
_lab = st.tuples(st.floats(0, 100, **_f), st.floats(-128, 128, **_f), st.floats(-128, 128, **_f))


def _hue_gap_to_seam(p, q):
    cb7 = ((np.hypot(p[1], p[2]) + np.hypot(q[1], q[2])) / 2) ** 7
    g = 0.5 * (1 - np.sqrt(cb7 / (cb7 + 25.0 ** 7)))
    h1, h2 = (np.degrees(np.arctan2(x[2], (1 + g) * x[1])) % 360 for x in (p, q))
    return abs(abs(h1 - h2) - 180)


@settings(max_examples=300, deadline=None, database=None)
@given(_lab, _lab)
def test_delta_e_2000_property(p, q):
    p, q = np.array(p), np.array(q)
    d = float(J.delta_e_2000(p, q))
    assert d >= 0
    assert d == pytest.approx(float(J.delta_e_2000(q, p)), rel=1e-12, abs=1e-12)  # symmetric
    assume(_hue_gap_to_seam(p, q) > 1e-6)
    assert d == pytest.approx(float(colour.delta_E(p, q, method="CIE 2000")), rel=1e-9, abs=1e-10)


# Sharma, Wu & Dalal (2005), Table 1: L1 a1 b1 L2 a2 b2 ΔE00 (all 34 pairs).
SHARMA = np.array([
    [50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425],
    [50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615],
    [50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412],
    [50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000],
    [50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669],
    [50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195],
    [50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045],
    [50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461],
    [50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065],
    [50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492],
    [50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977],
    [50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030],
    [50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000],
    [50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000],
    [60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644],
    [63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630],
    [61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731],
    [35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645],
    [22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373],
    [36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146],
    [90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441],
    [90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381],
    [6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377],
    [2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082],
])


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_sharma_2005_table(dt):
    a, b, published = SHARMA[:, :3].astype(dt), SHARMA[:, 3:6].astype(dt), SHARMA[:, 6]
    got = np.asarray(J.delta_e_2000(a, b), dtype=np.float64)
    np.testing.assert_array_equal(np.round(got, 4), published)
    np.testing.assert_array_equal(np.round(np.asarray(J.delta_e_2000(b, a), np.float64), 4), published)
    if dt == np.float64:
        np.testing.assert_allclose(got, colour.delta_E(SHARMA[:, :3], SHARMA[:, 3:6], method="CIE 2000"),
                                   rtol=1e-12)


# --------------------------------------------------------------------------- dtypes, shapes


@pytest.mark.parametrize("dt", [np.float32, np.float64])
def test_dtype_preserved(dt):
    x = jax.ShapeDtypeStruct((5, 3), dt)
    for f in (C.srgb_to_linear, C.linear_to_srgb, C.srgb_to_xyz, C.xyz_to_lab, C.srgb_to_lab):
        assert jax.eval_shape(f, x).dtype == dt
    for f in (C.delta_e_2000, C.delta_e_2000_srgb):
        assert jax.eval_shape(f, x, x).dtype == dt
        assert jax.eval_shape(jax.grad(lambda a, b: f(a, b).sum()), x, x).dtype == dt
    assert jax.eval_shape(C.srgb_to_lab, jax.ShapeDtypeStruct((3,), np.int32)).dtype == jnp.float64


def test_eager_equals_jit():
    eager = C.delta_e_2000_srgb(SRGB, SRGB2)
    np.testing.assert_allclose(eager, jax.jit(C.delta_e_2000_srgb)(SRGB, SRGB2), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(eager, J.delta_e_2000_srgb(SRGB, SRGB2), rtol=1e-13, atol=1e-13)


def test_shapes_broadcast_jit():
    x, y = SRGB[:12].reshape(3, 4, 3), np.array([0.2, 0.4, 0.6])
    assert jax.eval_shape(C.srgb_to_lab, x).shape == (3, 4, 3)
    assert jax.eval_shape(C.delta_e_2000_srgb, x, y).shape == (3, 4)
    assert jax.eval_shape(C.delta_e_2000, x[None], x[:, None]).shape == (3, 3, 4)
    np.testing.assert_allclose(J.delta_e_2000_srgb(x, y),
                               colour.delta_E(ref_lab(x), ref_lab(y), method="CIE 2000"), rtol=1e-12)
    with pytest.raises(ValueError):
        C.srgb_to_xyz(np.zeros(4))
    with pytest.raises(ValueError):
        C.delta_e_2000(np.zeros(3), np.zeros((2, 2)))


# ------------------------------------------------------------------------------- gradients

SPECIAL_SRGB = np.array([[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5], [0.04045] * 3, [0.0031308] * 3,
                         [0, 0, 0.04045], [1, 0, 0], [1e-30, 0, 0], [0.3, 0.6, 0.2]])
_KNEE_L = 116 * (6 / 29) - 16  # L* at the cube-root knee
NEUTRAL_LAB = np.array([[50, 0, 0], [0, 0, 0], [100, 0, 0], [_KNEE_L, 0, 0], [50, 0, 1e-30]])
OTHER_LAB = np.array([[50, 0, 0], [60, 1e-20, 0], [40, 3, -4], [0, 0, 0]])


def _special_inputs(dt):
    c = SPECIAL_SRGB
    c2 = np.concatenate([c, np.broadcast_to([0.3, 0.6, 0.2], c.shape), np.zeros_like(c)])
    l1 = np.repeat(NEUTRAL_LAB, len(OTHER_LAB) + 1, axis=0)
    l2 = np.concatenate([np.concatenate([[n], OTHER_LAB]) for n in NEUTRAL_LAB])
    xyz = np.stack([np.full(3, 216 / 24389) * C.D65, np.zeros(3), np.ones(3)])
    # Rows: c (9); (c1, c2) pairs: identical, vs generic, vs black (27); Lab pairs (25, first of
    # each group of 5 identical); XYZ at the knee, black, Y > 1.
    return tuple(x.astype(dt) for x in (c, np.concatenate([c, c, c]), c2, l1, l2, xyz))


def _all_jacobians(jac):
    """One jitted program: per-row Jacobians of every function w.r.t. every argument."""
    def f(c, c1, c2, l1, l2, xyz):
        def v(g, *a):
            return jax.vmap(jac(g, argnums=tuple(range(len(a)))))(*a)
        return dict(linear_to_srgb=v(C.linear_to_srgb, c), srgb_to_lab=v(C.srgb_to_lab, c),
                    delta_e_2000_srgb=v(C.delta_e_2000_srgb, c1, c2),
                    delta_e_2000=v(C.delta_e_2000, l1, l2), xyz_to_lab=v(C.xyz_to_lab, xyz))
    return jit(f)


JACOBIANS = {"jacfwd": _all_jacobians(jax.jacfwd), "jacrev": _all_jacobians(jax.jacrev)}


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_grads_finite_at_special_points(dt):
    """Black, neutral greys (a = b = 0), identical colours, both knees, underflowing chroma."""
    args = _special_inputs(dt)
    fwd, rev = (jax.tree.map(np.asarray, JACOBIANS[k](*args)) for k in ("jacfwd", "jacrev"))
    for name, js in fwd.items():
        for i, (jf, jr) in enumerate(zip(js, rev[name])):
            assert jf.dtype == dt
            for mode, j in (("fwd", jf), ("rev", jr)):
                bad = ~np.isfinite(j).reshape(len(j), -1).all(axis=1)
                assert not bad.any(), (name, mode, i, np.flatnonzero(bad))
            np.testing.assert_allclose(jf, jr, rtol=1e-6 if dt == np.float64 else 1e-3,
                                       atol=1e-9 if dt == np.float64 else 1e-4, err_msg=name)
    # ΔE = 0 (bit-identical colours): subgradient 0 w.r.t. both arguments, in both modes.
    n = len(SPECIAL_SRGB)
    for jac in (fwd, rev):
        for j in jac["delta_e_2000_srgb"]:
            np.testing.assert_array_equal(j[:n], 0.0)
        for j in jac["delta_e_2000"]:
            np.testing.assert_array_equal(j[:: len(OTHER_LAB) + 1], 0.0)


def test_documented_gradient_values():
    gl = jit(jax.vmap(jax.grad(C.srgb_to_linear)))(jnp.array([0.0, 0.04045]))
    np.testing.assert_allclose(gl, 1 / 12.92, rtol=1e-15)             # linear side at the knee
    # Lab f(t) is C1 at the knee: one-sided slopes of L* in Y agree (116 * 841/108).
    eps = 216 / 24389
    dl = jit(jax.vmap(jax.grad(lambda y: C.xyz_to_lab(jnp.stack([y, y, y]) * C.D65)[0])))
    np.testing.assert_allclose(dl(jnp.array([eps, eps * (1 + 1e-9), eps * (1 - 1e-9)])),
                               116 * 841 / 108, rtol=1e-6)


def _central_diff(f, x, h):
    """Per-row d f(x_i) / d x_i (rows independent) by central differences, one call per sign."""
    e = h * np.eye(x.shape[-1])[:, None, :]                      # (3, 1, 3) -> (3, N, 3)
    return np.moveaxis((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h), 0, -1)


def test_grads_match_finite_differences():
    rng = np.random.default_rng(7)
    c1 = np.concatenate([rng.uniform(0.06, 0.95, (20, 3)), [[0.01, 0.02, 0.03]]])  # + linear segments
    c2 = np.concatenate([rng.uniform(0.06, 0.95, (20, 3)), [[0.5, 0.03, 0.02]]])
    l1, l2 = random_lab(84, rng)[-21:], random_lab(84, rng)[-21:]
    g_srgb = jit(jax.vmap(jax.grad(C.delta_e_2000_srgb, argnums=(0, 1))))(c1, c2)
    g_lab = jit(jax.vmap(jax.grad(C.delta_e_2000, argnums=(0, 1))))(l1, l2)
    j_lab = jit(jax.vmap(jax.jacrev(C.srgb_to_lab)))(c1)
    tol = dict(rtol=1e-6, atol=1e-6)

    def fd(f, x, y, h, wrt):  # both arguments as (3, N, 3): one compile per function
        y = np.broadcast_to(y, (3,) + y.shape)
        return _central_diff(lambda z: f(z, y) if wrt == 0 else f(y, z), x, h)

    np.testing.assert_allclose(g_srgb[0], fd(J.delta_e_2000_srgb, c1, c2, 1e-6, 0), **tol)
    np.testing.assert_allclose(g_srgb[1], fd(J.delta_e_2000_srgb, c2, c1, 1e-6, 1), **tol)
    np.testing.assert_allclose(j_lab, _central_diff(J.srgb_to_lab, c1, 1e-6), **tol)
    # Lab scale is 100: h = 1e-4 is the same relative step.
    np.testing.assert_allclose(g_lab[0], fd(J.delta_e_2000, l1, l2, 1e-4, 0), **tol)
    np.testing.assert_allclose(g_lab[1], fd(J.delta_e_2000, l2, l1, 1e-4, 1), **tol)

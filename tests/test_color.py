"""calib.color against colour-science 0.4 (independent truth) and Sharma et al. (2005)."""

import jax

jax.config.update("jax_enable_x64", True)

import colour  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra.numpy import arrays  # noqa: E402

from calib import color as C  # noqa: E402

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
    lin = C.srgb_to_linear(v.astype(dt))
    np.testing.assert_allclose(lin, colour.models.eotf_sRGB(v), **TOL[dt])
    l = np.concatenate([colour.models.eotf_sRGB(SRGB.ravel()), np.linspace(-0.01, 1.5, 101)])
    np.testing.assert_allclose(C.linear_to_srgb(l.astype(dt)),
                               colour.models.eotf_inverse_sRGB(l), **TOL[dt])
    np.testing.assert_allclose(C.linear_to_srgb(C.srgb_to_linear(v.astype(dt))), v, **TOL[dt])


def test_eotf_knee_follows_iec_threshold():
    # IEC 61966-2-1: linear segment for V <= 0.04045 (colour-science switches at 0.040449936,
    # the two pieces differ by 7e-7 relative in between).
    assert float(C.srgb_to_linear(0.04045)) == 0.04045 / 12.92
    assert float(C.linear_to_srgb(0.0031308)) == 0.0031308 * 12.92


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_srgb_to_xyz_matches_colour(dt):
    got = C.srgb_to_xyz(SRGB.astype(dt))
    np.testing.assert_allclose(got, colour.sRGB_to_XYZ(SRGB), **TOL[dt])
    ref = colour.sRGB_to_XYZ(SRGB, illuminant=C.CCS_D65, apply_cctf_decoding=True)
    np.testing.assert_allclose(got, ref, **TOL[dt])
    # Linear input: the matrix alone.
    lin = np.asarray(C.srgb_to_linear(SRGB))
    np.testing.assert_allclose(C.srgb_to_xyz(SRGB), colour.sRGB_to_XYZ(lin, apply_cctf_decoding=False),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(C.srgb_to_xyz(np.ones(3)), [0.9505, 1.0, 1.089], rtol=1e-12)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_xyz_to_lab_matches_colour(dt):
    xyz = np.concatenate([colour.sRGB_to_XYZ(SRGB), RNG.uniform(0, 0.01, (100, 3)),  # knee region
                          [[216 / 24389, 216 / 24389, 216 / 24389]]])
    atol = 1e-10 if dt == np.float64 else LAB_ATOL32
    np.testing.assert_allclose(C.xyz_to_lab(xyz.astype(dt)), colour.XYZ_to_Lab(xyz), rtol=0, atol=atol)
    d50 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D50"]
    np.testing.assert_allclose(C.xyz_to_lab(xyz.astype(dt), white=colour.xy_to_XYZ(d50)),
                               colour.XYZ_to_Lab(xyz, illuminant=d50), rtol=0, atol=atol)
    np.testing.assert_allclose(C.D65, colour.xy_to_XYZ(C.CCS_D65), rtol=1e-15)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_srgb_to_lab_matches_colour(dt):
    atol = 1e-10 if dt == np.float64 else LAB_ATOL32
    np.testing.assert_allclose(C.srgb_to_lab(SRGB.astype(dt)), ref_lab(SRGB), rtol=0, atol=atol)
    np.testing.assert_allclose(C.srgb_to_lab(np.zeros(3)), [0, 0, 0], atol=1e-12)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_delta_e_2000_matches_colour(dt):
    ref = colour.delta_E(LAB1, LAB2, method="CIE 2000")
    got = C.delta_e_2000(LAB1.astype(dt), LAB2.astype(dt))
    atol = 1e-10 if dt == np.float64 else 5e-4
    np.testing.assert_allclose(got, ref, rtol=0, atol=atol)
    assert np.all(np.asarray(got)[:40] == 0)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_delta_e_2000_srgb_matches_colour(dt):
    ref = colour.delta_E(ref_lab(SRGB), ref_lab(SRGB2), method="CIE 2000")
    got = C.delta_e_2000_srgb(SRGB.astype(dt), SRGB2.astype(dt))
    atol = 1e-10 if dt == np.float64 else 5e-4
    np.testing.assert_allclose(got, ref, rtol=0, atol=atol)


_de_jit = jax.jit(C.delta_e_2000)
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
    d = float(_de_jit(p, q))
    assert d >= 0
    assert d == pytest.approx(float(_de_jit(q, p)), rel=1e-12, abs=1e-12)  # symmetric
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
    got = np.asarray(C.delta_e_2000(a, b), dtype=np.float64)
    np.testing.assert_array_equal(np.round(got, 4), published)
    np.testing.assert_array_equal(np.round(np.asarray(C.delta_e_2000(b, a), np.float64), 4), published)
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
    assert C.srgb_to_lab(np.ones(3, np.int32)).dtype == jnp.float64
    assert C.delta_e_2000_srgb(SRGB[:4].astype(dt), SRGB2[:4].astype(dt)).dtype == dt  # eager too


def test_shapes_broadcast_jit():
    x, y = SRGB[:12].reshape(3, 4, 3), np.array([0.2, 0.4, 0.6])
    assert jax.eval_shape(C.srgb_to_lab, x).shape == (3, 4, 3)
    assert jax.eval_shape(C.delta_e_2000_srgb, x, y).shape == (3, 4)
    assert jax.eval_shape(C.delta_e_2000, x[None], x[:, None]).shape == (3, 3, 4)
    np.testing.assert_allclose(jax.jit(C.delta_e_2000_srgb)(x, y),
                               colour.delta_E(ref_lab(x), ref_lab(y), method="CIE 2000"), rtol=1e-12)
    with pytest.raises(ValueError):
        C.srgb_to_xyz(np.zeros(4))
    with pytest.raises(ValueError):
        C.delta_e_2000(np.zeros(3), np.zeros((2, 2)))


# ------------------------------------------------------------------------------- gradients

SPECIAL_SRGB = np.array([[0, 0, 0], [1, 1, 1], [0.5, 0.5, 0.5], [0.04045] * 3, [0.0031308] * 3,
                         [0, 0, 0.04045], [1, 0, 0], [1e-30, 0, 0], [0.3, 0.6, 0.2]])


def _assert_finite_jacobians(f, *batches):
    """Forward and reverse Jacobians of f w.r.t. all arguments, batched over rows (one jit each)."""
    argnums = tuple(range(len(batches)))
    for jac in (jax.jacfwd, jax.jacrev):
        for i, j in enumerate(jax.jit(jax.vmap(jac(f, argnums=argnums)))(*batches)):
            bad = ~np.isfinite(np.asarray(j)).reshape(len(j), -1).all(axis=1)
            assert not bad.any(), (f.__name__, jac.__name__, i, [b[bad] for b in batches])


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_grads_finite_at_special_points(dt):
    c = SPECIAL_SRGB.astype(dt)
    _assert_finite_jacobians(C.linear_to_srgb, c)
    _assert_finite_jacobians(C.srgb_to_lab, c)  # covers srgb_to_linear, srgb_to_xyz, xyz_to_lab
    other = np.concatenate([c, np.broadcast_to(np.asarray([0.3, 0.6, 0.2], dt), c.shape),
                            np.zeros_like(c)])                  # identical, generic, black
    _assert_finite_jacobians(C.delta_e_2000_srgb, np.concatenate([c, c, c]), other)


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_grads_finite_in_lab_special_cases(dt):
    knee = 116 * (6 / 29) - 16  # L* at the cube-root knee
    neutral = np.array([[50, 0, 0], [0, 0, 0], [100, 0, 0], [knee, 0, 0], [50, 0, 1e-30]])
    others = np.array([[50, 0, 0], [60, 1e-20, 0], [40, 3, -4], [0, 0, 0]])
    p = np.repeat(neutral, len(others) + 1, axis=0)
    q = np.concatenate([np.concatenate([[n], others]) for n in neutral])  # incl. p == q
    _assert_finite_jacobians(C.delta_e_2000, p.astype(dt), q.astype(dt))
    xyz = np.stack([np.full(3, 216 / 24389) * C.D65, np.zeros(3), np.ones(3)]).astype(dt)
    _assert_finite_jacobians(C.xyz_to_lab, xyz)


def test_documented_gradient_values():
    c, lab = jnp.array([0.3, 0.6, 0.2]), jnp.array([50.0, 0.0, 0.0])
    # ΔE = 0 (bit-identical L*a*b*): subgradient 0, whichever argument is differentiated.
    g = jax.jit(jax.grad(C.delta_e_2000_srgb, argnums=(0, 1)))
    np.testing.assert_array_equal(np.asarray(g(c, c)), 0.0)
    np.testing.assert_array_equal(np.asarray(jax.jit(jax.grad(C.delta_e_2000, argnums=(0, 1)))(lab, lab)), 0.0)
    gl = jax.jit(jax.vmap(jax.grad(C.srgb_to_linear)))(jnp.array([0.0, 0.04045]))
    np.testing.assert_allclose(gl, 1 / 12.92, rtol=1e-15)             # linear side at the knee
    # Lab f(t) is C1 at the knee: one-sided slopes of L* in Y agree (116 * 841/108).
    eps = 216 / 24389
    dl = jax.jit(jax.vmap(jax.grad(lambda y: C.xyz_to_lab(jnp.stack([y, y, y]) * C.D65)[0])))
    np.testing.assert_allclose(dl(jnp.array([eps, eps * (1 + 1e-9), eps * (1 - 1e-9)])),
                               116 * 841 / 108, rtol=1e-6)


def _central_diff(f, x, h=1e-6):
    """d f / d x by central differences; f broadcasts over a leading axis (one call)."""
    e = h * np.eye(x.size).reshape((x.size,) + x.shape)
    return np.moveaxis((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h), 0, -1)


def test_grads_match_finite_differences():
    rng = np.random.default_rng(7)
    de_srgb, de_lab, to_lab = jax.jit(C.delta_e_2000_srgb), jax.jit(C.delta_e_2000), jax.jit(C.srgb_to_lab)
    g_srgb = jax.jit(jax.grad(C.delta_e_2000_srgb, argnums=(0, 1)))
    g_lab = jax.jit(jax.jacfwd(C.delta_e_2000, argnums=(0, 1)))
    j_lab = jax.jit(jax.jacrev(C.srgb_to_lab))
    pts = [(rng.uniform(0.06, 0.95, 3), rng.uniform(0.06, 0.95, 3)) for _ in range(20)]
    pts.append((np.array([0.01, 0.02, 0.03]), np.array([0.5, 0.03, 0.02])))  # both linear segments
    for c1, c2 in pts:
        g1, g2 = g_srgb(c1, c2)
        np.testing.assert_allclose(g1, _central_diff(lambda x: de_srgb(x, c2), c1), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(g2, _central_diff(lambda x: de_srgb(c1, x), c2), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(j_lab(c1), _central_diff(to_lab, c1), rtol=1e-6, atol=1e-6)
    lab1, lab2 = random_lab(400, rng)[-20:], random_lab(400, rng)[-20:]
    for l1, l2 in zip(lab1, lab2):
        g1, g2 = g_lab(l1, l2)
        # h = 1e-4 on a scale of 100: same relative step as above.
        np.testing.assert_allclose(g1, _central_diff(lambda x: de_lab(x, l2), l1, 1e-4), rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(g2, _central_diff(lambda x: de_lab(l1, x), l2, 1e-4), rtol=1e-6, atol=1e-8)

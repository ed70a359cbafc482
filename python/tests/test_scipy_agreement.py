"""sdtk against scipy on random well-posed problems (seeded, many realizations, stated tolerances).

c2d: scipy.signal.cont2discrete; care, dare, lqr, dlqr, lqe, dlqe, kalmd and lqrd:
scipy.linalg.solve_continuous_are and solve_discrete_are (with cross term S and descriptor E),
kalmd's and lqrd's sampled weights by Van Loan's exponential (scipy.linalg.expm); h2norm:
scipy.linalg.solve_continuous_lyapunov / solve_discrete_lyapunov. Realizations are drawn so that
the problems are well conditioned (Q, R positive definite, random (A, B) controllable with
probability one); the tolerance is relative to the solution's norm.
"""
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as ss

import sdtk

SEEDS = range(20)
RICCATI_RTOL = 1e-8   # ||X - X_scipy||_F / ||X_scipy||_F
C2D_RTOL = 1e-10      # matrices of the exact maps (zoh, euler)
FREQ_RTOL = 1e-9      # transfer function values of realization-dependent maps (tustin, foh)


def random_system(rng, n=None, m=None, p=None):
    n = n or int(rng.integers(2, 7))
    m = m or int(rng.integers(1, 4))
    p = p or int(rng.integers(1, 4))
    # Eigenvalues in the left half plane and moderately fast, so e^{AT} is well scaled.
    A = rng.standard_normal((n, n)) - 1.5 * np.eye(n)
    return A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))


def spd(rng, k):
    M = rng.standard_normal((k, k))
    return M @ M.T + 0.5 * np.eye(k)


def random_cross_weighted(rng):
    """A random plant with Q, R positive definite and a cross weight small enough that
    Q - S R^-1 S' stays positive definite."""
    A, B, _, _ = random_system(rng)
    n, m = B.shape
    Q, R = spd(rng, n), spd(rng, m)
    return A, B, Q, R, 0.1 * rng.standard_normal((n, m))


def random_noise_model(rng):
    """A random plant with two noise inputs G and positive definite Qn, Rn."""
    A, _, C, _ = random_system(rng)
    return A, C, rng.standard_normal((A.shape[0], 2)), spd(rng, 2), spd(rng, C.shape[0])


def freq_response(A, B, C, D, z):
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("method", ["zoh", "euler"])
def test_c2d_matrices_match_cont2discrete(seed, method):
    rng = np.random.default_rng(seed)
    A, B, C, D = random_system(rng)
    Ts = float(rng.uniform(0.001, 0.2))
    ref = ss.cont2discrete((A, B, C, D), Ts, method=method)
    d = sdtk.c2d((A, B, C, D), Ts, method)
    assert d.Ts == Ts
    for ours, theirs in zip(d, ref[:4]):
        np.testing.assert_allclose(ours, theirs, rtol=C2D_RTOL, atol=C2D_RTOL * np.abs(theirs).max())


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("method,scipy_method", [("tustin", "bilinear"), ("foh", "foh"),
                                                 ("backward-euler", "backward_diff")])
def test_c2d_transfer_function_matches_cont2discrete(seed, method, scipy_method):
    # These maps fix H(z), not the state coordinates: compare H on the unit circle and the poles.
    rng = np.random.default_rng(seed)
    A, B, C, D = random_system(rng)
    Ts = float(rng.uniform(0.001, 0.2))
    ref = ss.cont2discrete((A, B, C, D), Ts, method=scipy_method)
    d = sdtk.c2d((A, B, C, D), Ts, method)
    for w in np.pi / Ts * np.array([1e-3, 0.1, 0.5, 0.9]):
        z = np.exp(1j * w * Ts)
        h_ref = freq_response(*ref[:4], z)
        np.testing.assert_allclose(freq_response(d.A, d.B, d.C, d.D, z), h_ref, rtol=FREQ_RTOL,
                                   atol=FREQ_RTOL * np.abs(h_ref).max())
    np.testing.assert_allclose(np.sort_complex(sdtk.poles(d)), np.sort_complex(np.linalg.eigvals(ref[0])),
                               rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_zoh_then_d2c_is_identity(seed):
    rng = np.random.default_rng(seed)
    A, B, C, D = random_system(rng)
    back = sdtk.d2c(sdtk.c2d((A, B, C, D), 0.01), "zoh")
    np.testing.assert_allclose(back.A, A, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(back.B, B, rtol=1e-8, atol=1e-9)
    assert back.Ts == 0


def check_riccati(ours, X_ref):
    scale = np.linalg.norm(X_ref)
    assert np.linalg.norm(ours.X - X_ref) <= RICCATI_RTOL * scale
    np.testing.assert_allclose(ours.X, ours.X.T, atol=1e-12 * scale)
    assert ours.relative_residual < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_care_matches_solve_continuous_are(seed):
    rng = np.random.default_rng(100 + seed)
    A, B, _, _ = random_system(rng)
    n, m = B.shape
    A = A + 2.0 * np.eye(n)  # unstable open loop: the stabilizing solution is not the trivial one
    Q, R = spd(rng, n), spd(rng, m)
    s = sdtk.care(A, B, Q, R)
    check_riccati(s, sla.solve_continuous_are(A, B, Q, R))
    assert np.all(s.eig.real < 0)
    np.testing.assert_allclose(s.K, np.linalg.solve(R, B.T @ s.X), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_care_with_cross_term_and_descriptor(seed):
    rng = np.random.default_rng(200 + seed)
    A, B, Q, R, S = random_cross_weighted(rng)
    n = A.shape[0]
    E = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    s = sdtk.care(A, B, Q, R, S=S, E=E)
    # scipy 1.10's default balancing with a descriptor E fails on 5 of these 20 realizations
    # ("eigenvalues too close to the imaginary axis") and returns a non-solution (residual
    # 0.6-0.8) on 2; without balancing it agrees with sdtk to 1e-14 on all 20.
    check_riccati(s, sla.solve_continuous_are(A, B, Q, R, e=E, s=S, balanced=False))
    K = np.linalg.solve(R, B.T @ s.X @ E + S.T)
    assert np.all(sla.eigvals(A - B @ K, E).real < 0)


@pytest.mark.parametrize("seed", SEEDS)
def test_dare_matches_solve_discrete_are(seed):
    rng = np.random.default_rng(300 + seed)
    A, B, _, _ = random_system(rng)
    n, m = B.shape
    Ad = sla.expm(0.3 * (A + 2.0 * np.eye(n)))  # some modes outside the unit circle
    Q, R = spd(rng, n), spd(rng, m)
    S = 0.1 * rng.standard_normal((n, m))
    s = sdtk.dare(Ad, B, Q, R, S=S)
    check_riccati(s, sla.solve_discrete_are(Ad, B, Q, R, s=S))
    assert np.all(np.abs(s.eig) < 1)


@pytest.mark.parametrize("seed", SEEDS)
def test_dlqr_gain_from_the_scipy_solution(seed):
    rng = np.random.default_rng(400 + seed)
    A, B, _, _ = random_system(rng)
    d = sdtk.c2d((A + 1.0 * np.eye(A.shape[0]), B), 0.05)
    Q, R = spd(rng, A.shape[0]), spd(rng, B.shape[1])
    K, X, eig = sdtk.dlqr(d.A, d.B, Q, R)
    Xs = sla.solve_discrete_are(d.A, d.B, Q, R)
    Ks = np.linalg.solve(R + d.B.T @ Xs @ d.B, d.B.T @ Xs @ d.A)
    np.testing.assert_allclose(K, Ks, rtol=1e-8, atol=1e-10 * np.abs(Ks).max())
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(np.linalg.eigvals(d.A - d.B @ Ks)), atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_lqe_is_the_dual_care(seed):
    rng = np.random.default_rng(500 + seed)
    A, C, G, Qn, Rn = random_noise_model(rng)
    L, P, eig = sdtk.lqe(A, G, C, Qn, Rn)
    Ps = sla.solve_continuous_are(A.T, C.T, G @ Qn @ G.T, Rn)
    assert np.linalg.norm(P - Ps) <= RICCATI_RTOL * np.linalg.norm(Ps)
    np.testing.assert_allclose(L, P @ C.T @ np.linalg.inv(Rn), rtol=1e-9, atol=1e-12)
    assert np.all(eig.real < 0)


def van_loan(A, B, Q, R, N, Ts):
    """[Qd Nd; Nd' Rd] = int_0^Ts e^{F's} W e^{Fs} ds by one exponential (Van Loan 1978)."""
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n], F[:n, n:] = A, B
    W = np.block([[Q, N], [N.T, R]])
    big = np.block([[-F.T, W], [np.zeros_like(F), F]]) * Ts
    e = sla.expm(big)
    phi = e[n + m:, n + m:]
    M = phi.T @ e[:n + m, n + m:]
    M = (M + M.T) / 2
    return phi[:n, :n], phi[:n, n:], M[:n, :n], M[n:, n:], M[:n, n:]


@pytest.mark.parametrize("seed", range(10))
def test_lqrd_is_dlqr_of_the_van_loan_weights(seed):
    rng = np.random.default_rng(600 + seed)
    A, B, _, _ = random_system(rng)
    n, m = B.shape
    Q, R = spd(rng, n), spd(rng, m)
    N = np.zeros((n, m))
    Ts = float(rng.uniform(0.005, 0.1))
    d = sdtk.lqrd(A, B, Q, R, Ts)
    Ad, Bd, Qd, Rd, Nd = van_loan(A, B, Q, R, N, Ts)
    for ours, ref in [(d.Ad, Ad), (d.Bd, Bd), (d.Qd, Qd), (d.Rd, Rd), (d.Nd, Nd)]:
        np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(ref).max()))
    Xs = sla.solve_discrete_are(Ad, Bd, Qd, Rd, s=Nd)
    assert np.linalg.norm(d.X - Xs) <= RICCATI_RTOL * np.linalg.norm(Xs)


@pytest.mark.parametrize("seed", SEEDS)
def test_lqr_gain_from_the_scipy_solution(seed):
    A, B, Q, R, N = random_cross_weighted(np.random.default_rng(700 + seed))
    K, X, eig = sdtk.lqr(A, B, Q, R, N)
    Xs = sla.solve_continuous_are(A, B, Q, R, s=N)
    Ks = np.linalg.solve(R, B.T @ Xs + N.T)
    assert np.linalg.norm(X - Xs) <= RICCATI_RTOL * np.linalg.norm(Xs)
    np.testing.assert_allclose(K, Ks, rtol=1e-8, atol=1e-10 * np.abs(Ks).max())
    np.testing.assert_allclose(np.sort_complex(eig), np.sort_complex(np.linalg.eigvals(A - B @ Ks)), atol=1e-8)


def dual_dare_gains(A, G, C, Qn, Rn):
    """P of the filter DARE (scipy, as the dual of the control DARE), M, L and Z from it."""
    P = sla.solve_discrete_are(A.T, C.T, G @ Qn @ G.T, Rn)
    S = C @ P @ C.T + Rn
    M = P @ C.T @ np.linalg.inv(S)
    return P, M, A @ P @ C.T @ np.linalg.inv(S), P - M @ C @ P


@pytest.mark.parametrize("seed", SEEDS)
def test_dlqe_is_the_dual_dare(seed):
    rng = np.random.default_rng(800 + seed)
    A, _, C, _ = random_system(rng)
    A = sdtk.c2d((A + 1.0 * np.eye(A.shape[0]), np.zeros((A.shape[0], 1))), 0.05).A  # some modes unstable
    n, p = A.shape[0], C.shape[0]
    G = rng.standard_normal((n, 2))
    Qn, Rn = spd(rng, 2), spd(rng, p)
    k = sdtk.dlqe(A, G, C, Qn, Rn)
    P, M, L, Z = dual_dare_gains(A, G, C, Qn, Rn)
    assert np.linalg.norm(k.P - P) <= RICCATI_RTOL * np.linalg.norm(P)
    for ours, ref in [(k.M, M), (k.L, L), (k.Z, Z)]:
        np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(ref).max()))
    assert np.all(np.abs(k.eig) < 1)


@pytest.mark.parametrize("seed", range(10))
def test_kalmd_is_dlqe_of_the_van_loan_noise(seed):
    rng = np.random.default_rng(900 + seed)
    A, C, G, Qn, Rn = random_noise_model(rng)
    n = A.shape[0]
    Ts = float(rng.uniform(0.005, 0.1))
    k = sdtk.kalmd(A, C, Qn, Rn, Ts, G)
    # Qd = int_0^Ts e^{As} G Qn G' e^{A's} ds: Van Loan's exponential of [-A GQnG'; 0 A'] Ts.
    big = sla.expm(np.block([[-A, G @ Qn @ G.T], [np.zeros((n, n)), A.T]]) * Ts)
    Ad = big[n:, n:].T
    Qd = Ad @ big[:n, n:]
    Qd = (Qd + Qd.T) / 2
    np.testing.assert_allclose(k.Ad, Ad, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(k.Qd, Qd, rtol=1e-9, atol=1e-12 * np.abs(Qd).max())
    np.testing.assert_allclose(k.Rd, Rn / Ts, rtol=1e-12)
    P, M, L, Z = dual_dare_gains(Ad, np.eye(n), C, Qd, Rn / Ts)
    assert np.linalg.norm(k.P - P) <= RICCATI_RTOL * np.linalg.norm(P)
    np.testing.assert_allclose(k.M, M, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(M).max()))


@pytest.mark.parametrize("seed", SEEDS)
def test_h2norm_from_the_scipy_gramian(seed):
    rng = np.random.default_rng(1000 + seed)
    A, B, C, D = random_system(rng)
    A -= max(0.0, np.linalg.eigvals(A).real.max() + 0.5) * np.eye(A.shape[0])  # stable: a finite norm
    W = sla.solve_continuous_lyapunov(A, -B @ B.T)
    ours = sdtk.h2norm(sdtk.StateSpace(A, B, C, np.zeros_like(D)))
    assert ours == pytest.approx(np.sqrt(np.trace(C @ W @ C.T)), rel=1e-9)
    assert sdtk.h2norm(sdtk.StateSpace(A, B, C, D)) == np.inf  # continuous D != 0
    d = sdtk.c2d((A, B, C, D), 0.02)
    Wd = sla.solve_discrete_lyapunov(d.A, d.B @ d.B.T)
    assert sdtk.h2norm(d) == pytest.approx(np.sqrt(np.trace(d.C @ Wd @ d.C.T + d.D @ d.D.T)), rel=1e-9)
    assert sdtk.h2norm(sdtk.StateSpace(A + 3.0 * np.eye(A.shape[0]), B, C)) == np.inf  # unstable
